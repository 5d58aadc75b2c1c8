// The hard-case corpus (scenes/hard/, written by scenes/make_scenes.py): every method on every
// case, run as a user runs it (the caustic command), at low resolution and with a time bound.
// Each case says in asset.extras.expect what every method must satisfy there:
//   every case:  exit 0 with finite, non-negative pixels in bounded time, or (kind "error")
//                exit 2 with one error line naming the problem and no output file;
//   "black":     every pixel exactly 0, for every method;
//   "exact":     the image mean equals `value`: the unbiased methods within a z-test at
//                alpha = 1e-4 (Sidak over the corpus' ~30 such tests gives a family rate of
//                0.3 %), each with its standard error small enough to see a 1 % (a = 0.99)
//                or 2 % (a = 0.999) error; photon mapping within twice that, as a bound:
//                its error is a density-estimation bias plus the photon maps' noise, which
//                the eye samples' variance does not show; methods the case lists in
//                `exact_also` (not complete, but the case needs no more than they solve:
//                radiosity in the closed diffuse furnaces) within twice it as well;
//   "invariant": each method's image mean equals its own on the reference scene;
//   "agree":     the methods that solve the whole equation agree with path.
// Comparisons of unbiased image means use the variance layer (per-pixel variance of the mean)
// for path and independent repeats for the light tracer and bdpt, whose splats have no
// per-pixel count; `exclude` removes methods from a case's claim, "exact" included;
// biased methods are compared within a stated relative bound.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"
#include "passes/options.h"
#include "stats.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;

constexpr double kTimeBound = 90;  // seconds per run: a hang detector, not a speed test
constexpr double kAlpha = 1e-4;    // z-tests of the unbiased methods

struct Case {
  std::string name;
  nlohmann::json expect;
  std::string path() const {
    return std::string(CAUSTIC_SOURCE_DIR) + "/scenes/hard/" + name + "/" + name + ".gltf";
  }
};

std::vector<Case> corpus() {
  std::vector<Case> cases;
  for (const auto& e : fs::directory_iterator(std::string(CAUSTIC_SOURCE_DIR) + "/scenes/hard")) {
    const std::string name = e.path().filename().string();
    const auto doc = nlohmann::json::parse(test::slurp(e.path() / (name + ".gltf")));
    cases.push_back({name, doc["asset"]["extras"]["expect"]});
  }
  std::sort(cases.begin(), cases.end(),
            [](const Case& a, const Case& b) { return a.name < b.name; });
  return cases;
}

/// One render's image mean (over pixels and channels) and the standard error of that mean
/// from the variance layer (0 where the method has none).
struct Mean {
  double mean = 0, se = 0;
  int dof = 0;  // degrees of freedom of se: 0 for the variance layer's (many samples)
  bool finite = true, black = true;
};

Mean image_mean(const Image& img) {
  Mean m;
  int var[3] = {-1, -1, -1};
  for (size_t i = 0; i < img.channels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (img.channels[i] == std::string("variance.") + "RGB"[c]) var[c] = static_cast<int>(i);
  double sum = 0, var_sum = 0;
  const double n = 3.0 * img.width * img.height;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) {
        const float v = img.at(x, y, c);
        if (!std::isfinite(v) || v < 0) m.finite = false;
        if (v != 0) m.black = false;
        sum += v;
        if (var[c] >= 0) var_sum += img.at(x, y, var[c]);
      }
  m.mean = sum / n;
  // Channels of one pixel are correlated (one path carries all three): bound the variance of
  // their average by the worst case, perfect correlation (3^2 / 3^2 per pixel summed).
  m.se = std::sqrt(var_sum * 3) / n;
  return m;
}

struct RunOut {
  test::CommandResult result;
  double seconds = 0;
  std::optional<Image> image;
};

class HardCases : public ::testing::TestWithParam<std::string> {
 protected:
  RunOut render(const std::string& scene, const std::string& method, int spp, uint64_t seed) {
    const std::string out = (tmp_.path() / "out.exr").string();
    fs::remove(out);
    std::vector<std::string> args = {"render",   scene,
                                     "--method", method,
                                     "--width",  "16",
                                     "--height", "16",
                                     "--spp",    std::to_string(spp),
                                     "--seed",   std::to_string(seed),
                                     "--aov",    "variance",
                                     "-q",       "-o",
                                     out};
    if (uses_photon_maps(parse_method(method)))
      args.insert(args.end(), {"--photons", "20k", "--caustic-photons", "10k"});
    args.insert(args.end(), flags_.begin(), flags_.end());
    const auto start = std::chrono::steady_clock::now();
    RunOut run{test::run_caustic(args, tmp_.path()), 0, std::nullopt};
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (run.result.status == 0 && fs::exists(out)) run.image = read_image(out);
    return run;
  }

  /// Image mean of `method` on `scene` with its standard error: from the variance layer, or,
  /// for the light tracer (no per-pixel counts) and bdpt (whose variance layer holds its camera
  /// side only, not its light paths' splats), from 8 independent repeats.
  std::optional<Mean> measure(const std::string& scene, const std::string& method, int spp) {
    const int repeats = method == "light" || method == "bdpt" ? 8 : 1;
    std::vector<double> means;
    Mean total;
    for (int r = 0; r < repeats; ++r) {
      RunOut run = render(scene, method, std::max(spp / repeats, 1), 11 + r);
      EXPECT_EQ(run.result.status, 0) << scene << " " << method << ": " << run.result.err;
      EXPECT_LT(run.seconds, kTimeBound) << scene << " " << method;
      if (!run.image) return std::nullopt;
      const Mean m = image_mean(*run.image);
      EXPECT_TRUE(m.finite) << scene << " " << method;
      means.push_back(m.mean);
      total = m;
    }
    if (repeats > 1) {
      const test::MeanVar mv = test::mean_var(means);
      total.mean = mv.mean;
      total.se = std::sqrt(mv.var / repeats);
      total.dof = repeats - 1;
    }
    return total;
  }

  test::TempDir tmp_{"caustic-hard"};
  std::vector<std::string> flags_;  // the case's extra render flags
};

bool complete(const std::string& method) { return method_info(parse_method(method)).complete; }
bool unbiased(const std::string& method) { return method_info(parse_method(method)).unbiased; }

std::vector<std::string> method_names() {
  std::vector<std::string> v;
  for (const MethodInfo& m : methods()) v.emplace_back(m.name);
  return v;
}

/// a vs b: a z-test where both have standard errors (unbiased methods), else a relative bound.
void expect_same(const std::string& what, const Mean& a, const Mean& b, bool statistical,
                 double relative_bound) {
  const double diff = a.mean - b.mean;
  if (statistical && a.se + b.se > 0) {
    const double z = diff / std::sqrt(a.se * a.se + b.se * b.se);
    const int dof = std::max(a.dof, b.dof);  // (Welch's would lie between the two)
    const double p = dof > 0 ? test::t_two_sided_p(z, dof) : test::z_two_sided_p(z);
    EXPECT_GT(p, kAlpha) << what << ": " << a.mean << " vs " << b.mean << " (z = " << z << ")";
  } else {
    EXPECT_LE(std::fabs(diff), relative_bound * std::max(std::fabs(b.mean), 1e-6))
        << what << ": " << a.mean << " vs " << b.mean;
  }
}

TEST_P(HardCases, EveryMethodSatisfiesTheCase) {
  Case c;
  for (const Case& k : corpus())
    if (k.name == GetParam()) c = k;
  const std::string kind = c.expect.value("kind", "finite");
  SCOPED_TRACE(c.name + " (" + kind + ")");
  if (c.expect.contains("flags")) flags_ = c.expect["flags"].get<std::vector<std::string>>();
  // Methods the case's claim is about (all, unless it names them); the others must still
  // finish with finite pixels.
  std::vector<std::string> claimed = method_names();
  if (c.expect.contains("methods")) claimed = c.expect["methods"].get<std::vector<std::string>>();
  if (c.expect.contains("exclude"))
    for (const std::string& m : c.expect["exclude"].get<std::vector<std::string>>())
      claimed.erase(std::remove(claimed.begin(), claimed.end(), m), claimed.end());
  auto claims = [&](const std::string& m) {
    return std::find(claimed.begin(), claimed.end(), m) != claimed.end();
  };
  const double bound = c.expect.value("bound", 0.05);
  std::vector<std::string> exact_also;
  if (c.expect.contains("exact_also"))
    exact_also = c.expect["exact_also"].get<std::vector<std::string>>();
  auto claims_exact = [&](const std::string& m) {
    return complete(m) || m == "light" ||
           std::find(exact_also.begin(), exact_also.end(), m) != exact_also.end();
  };
  for (const std::string& method : method_names()) {
    if (kind == "error") {
      RunOut run = render(c.path(), method, 1, 0);
      EXPECT_EQ(run.result.status, 2) << method << ": " << run.result.err;
      const auto lines = run.result.err_lines();
      ASSERT_EQ(lines.size(), 1u) << method << ": " << run.result.err;
      EXPECT_NE(lines[0].find(c.expect.value("message", "")), std::string::npos) << lines[0];
      EXPECT_FALSE(fs::exists(tmp_.path() / "out.exr"));
      continue;
    }
    if (kind == "exact" && claims(method) && claims_exact(method)) {
      const double value = c.expect["value"].get<double>();
      // The case's tolerance; the samples give a standard error of a third of it (a path's
      // relative spread is about 1 here: 1/(1-a) bounces, each of them a term).
      const double tol = c.expect.value("tolerance", 0.02);
      const int spp = static_cast<int>(std::ceil(1.0 / (256 * std::pow(tol / 3, 2)) * 1.5)) *
                      (method == "light" ? 2 : 1);
      const auto m = measure(c.path(), method, spp);
      if (!m) continue;
      if (unbiased(method)) {
        EXPECT_LT(m->se, tol * value / 3) << method << ": the test lacks power";
        expect_same(method, *m, Mean{value, 0}, true, 0);
      } else {
        expect_same(method, *m, Mean{value, 0}, false, 2 * tol);
      }
      continue;
    }
    const auto m = measure(c.path(), method, 8);
    if (!m) continue;
    if (!claims(method)) continue;
    if (kind == "black") {
      EXPECT_EQ(m->mean, 0.0) << method;
    }
    if (kind == "invariant") {
      const std::string ref = c.expect["reference"].get<std::string>();
      const bool self = ref == "raycast";
      const std::string ref_scene = self ? c.path()
                                         : std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + ref +
                                               "/" + fs::path(ref).filename().string() + ".gltf";
      const auto r = measure(ref_scene, self ? ref : method, 8);
      if (r) expect_same(method + " vs " + ref, *m, *r, unbiased(method), 0.03);
    }
    if (kind == "agree" && complete(method) && method != "path") {
      // path at 64 spp; the bound is the case's share of path's mean plus 4 of path's
      // standard errors (its noise on hard scenes is not small at this size).
      const auto r = measure(c.path(), "path", 64);
      if (r) {
        const double diff = std::fabs(m->mean - r->mean);
        EXPECT_LE(diff, bound * std::fabs(r->mean) + 4 * r->se)
            << method << " vs path: " << m->mean << " vs " << r->mean << " +- " << r->se;
      }
    }
  }
}

std::vector<std::string> case_names() {
  std::vector<std::string> v;
  for (const Case& c : corpus()) v.push_back(c.name);
  return v;
}

INSTANTIATE_TEST_SUITE_P(Corpus, HardCases, ::testing::ValuesIn(case_names()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace caustic
