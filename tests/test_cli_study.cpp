// caustic study as a user runs it: help lists every flag; bad flags exit 2 with one
// `caustic: error:` line and no output folder; a tiny study writes csv, json and html.
#include <gtest/gtest.h>

#include <fstream>

#include "cli_util.h"

namespace caustic {
namespace {

using test::run_caustic;
using test::TempDir;

TEST(CliStudy, HelpListsEveryFlagWithDefaults) {
  TempDir cap("caustic-cli-study");
  auto r = run_caustic({"study", "--help"}, cap.path());
  ASSERT_EQ(r.status, 0);
  const std::string out = test::slurp(cap.path() / "stdout");
  for (const char* flag :
       {"--preset", "--methods", "--budgets", "--spp-budgets", "--repeats", "--reference",
        "--analytic", "--reference-time", "--reference-spp", "--param", "--out", "--width",
        "--height", "--sampler", "--seed", "--threads", "--camera", "--quiet"})
    EXPECT_NE(out.find(flag), std::string::npos) << flag;
  for (const char* preset : {"termination", "samplers", "gather-vs-shoot", "light-vs-bsdf",
                             "photon-count", "irradiance-cache", "progressive",
                             "progressive-furnace", "radiosity", "radiosity-caustics"})
    EXPECT_NE(out.find(preset), std::string::npos) << preset;
}

TEST(CliStudy, BadFlagsExitTwoWithOneLine) {
  const std::vector<std::vector<std::string>> cases = {
      {"--budgets", "1,,2"},
      {"--budgets", "-1"},
      {"--spp-budgets", "2.5"},
      {"--budgets", "1", "--spp-budgets", "2"},
      {"--repeats", "1"},
      {"--methods", "path,nope"},
      {"--param", "photons=10k"},  // path has no photons
      {"--param", "photons"},
      {"--methods", "pm", "--param", "photons=10k,10k"},
      {"--analytic", "2", "--reference", "x.exr"},
      {"--analytic", "-1"},
      {"--reference", "missing.exr"},
      {"--spp-budgets", "4", "--reference-time", "3"},
      {"--preset", "nope"},
      {"--preset", "termination", "--methods", "path"},
      {"--preset", "termination", "--reference-time", "3"},
      {"--out", "/no/such/folder/out"},
      {"--frobnicate"},
  };
  for (const auto& c : cases) {
    TempDir cap("caustic-cli-study");
    std::vector<std::string> args = {"study"};
    args.insert(args.end(), c.begin(), c.end());
    if (std::find(c.begin(), c.end(), "--out") == c.end()) {
      args.push_back("--out");
      args.push_back((cap.path() / "out").string());
    }
    auto r = run_caustic(args, cap.path());
    std::string joined;
    for (const auto& a : c) joined += a + " ";
    EXPECT_EQ(r.status, 2) << joined << r.err;
    auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << joined << r.err;
    EXPECT_EQ(lines[0].rfind("caustic: error: ", 0), 0u) << lines[0];
    EXPECT_FALSE(test::fs::exists(cap.path() / "out")) << joined;
  }
}

// A reference that cannot serve (another size, a truncated EXR, an 8-bit PNG) fails before any
// render: one line naming the file, exit 2, no output folder.
TEST(CliStudy, BadReferenceFailsBeforeRendering) {
  TempDir cap("caustic-cli-study");
  const std::string small = (cap.path() / "small.exr").string();
  ASSERT_EQ(run_caustic({"render", "scenes/furnace-0.5/furnace-0.5.gltf", "--width", "8",
                         "--height", "8", "--spp", "1", "-q", "-o", small},
                        cap.path())
                .status,
            0);
  const std::string bytes = test::slurp(small);
  const std::string truncated = (cap.path() / "truncated.exr").string();
  {
    std::ofstream f(truncated, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  const std::string png = (cap.path() / "reference.png").string();
  ASSERT_EQ(run_caustic(
                {"render", "scenes/furnace-0.5/furnace-0.5.gltf", "--width", "16", "--height", "16",
                 "--spp", "1", "-q", "-o", (cap.path() / "x.exr").string(), "--preview", png},
                cap.path())
                .status,
            0);
  for (const auto& [ref, message] :
       {std::pair{small, std::string("is 8x8 pixels, the study renders 16x16")},
        std::pair{truncated, std::string("cannot read image")},
        std::pair{png, std::string("must be an OpenEXR image")}}) {
    auto r = run_caustic(
        {"study", "scenes/furnace-0.5/furnace-0.5.gltf", "--width", "16", "--height", "16",
         "--budgets", "30", "--reference", ref, "--out", (cap.path() / "out").string()},
        cap.path());
    EXPECT_EQ(r.status, 2) << r.err;
    auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << r.err;
    EXPECT_NE(lines[0].find(ref), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find(message), std::string::npos) << lines[0];
    EXPECT_FALSE(test::fs::exists(cap.path() / "out"));
  }
}

TEST(CliStudy, TinyStudyWritesEveryOutput) {
  TempDir cap("caustic-cli-study");
  const auto out = cap.path() / "out";
  auto r = run_caustic(
      {"study", "scenes/furnace-0.5/furnace-0.5.gltf", "--methods", "path,light", "--spp-budgets",
       "1,2", "--repeats", "2", "--width", "16", "--analytic", "2", "--out", out.string()},
      cap.path());
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f :
       {"study.csv", "study.json", "report.html", "images/reference.png", "images/error-3.png"})
    EXPECT_TRUE(test::fs::is_regular_file(out / f)) << f;
  EXPECT_NE(r.err.find("efficiency"), std::string::npos) << r.err;  // the summary table
  const std::string csv = test::slurp(out / "study.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 2 methods x 2 budgets
}

}  // namespace
}  // namespace caustic
