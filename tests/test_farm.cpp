// Farm rendering (docs/farm.md): parts rendered as separate processes (--crop,
// --sample-range) merge to the single-process image; photon maps saved by caustic maps and
// loaded by caustic render give the shooting render's image; bad parts and map files get one
// error line, exit 2 and no output.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

using test::run_caustic;
using test::TempDir;

/// Runs caustic with `args` in `dir` and expects exit 0 (its stderr shown otherwise).
void expect_ok(const std::filesystem::path& dir, const std::vector<std::string>& args) {
  const auto r = run_caustic(args, dir);
  EXPECT_EQ(r.status, 0) << r.err;
}

/// Largest difference in units in the last place over every channel of two images of equal
/// size and channels (INT32_MAX for a size or channel mismatch).
int64_t max_ulps(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels) return INT32_MAX;
  int64_t worst = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    int32_t ia, ib;
    std::memcpy(&ia, &a.pixels[i], 4);
    std::memcpy(&ib, &b.pixels[i], 4);
    if (ia < 0) ia = INT32_MIN - ia;  // monotonic integer order of floats
    if (ib < 0) ib = INT32_MIN - ib;
    worst = std::max<int64_t>(worst, std::llabs(static_cast<int64_t>(ia) - ib));
  }
  return worst;
}

std::vector<std::string> with(std::vector<std::string> base, const std::vector<std::string>& more) {
  base.insert(base.end(), more.begin(), more.end());
  return base;
}

const std::vector<std::string> kCrops = {"0,0,20,15", "20,0,40,15", "0,15,20,30", "20,15,40,30"};
const std::vector<std::string> kRanges = {"0:2", "2:4", "4:7", "7:8"};

/// Renders `base` whole, as four crops and as four sample ranges (separate processes), merges
/// each set and returns the largest ulp differences (crops, ranges) against the whole image.
std::pair<int64_t, int64_t> split_and_merge(const std::vector<std::string>& base) {
  TempDir tmp("caustic-farm");
  const auto dir = tmp.path();
  expect_ok(dir, with(base, {"-o", (dir / "whole.exr").string()}));
  std::vector<std::string> crops = {"merge"}, ranges = {"merge"};
  for (size_t i = 0; i < 4; ++i) {
    crops.push_back((dir / ("c" + std::to_string(i) + ".exr")).string());
    expect_ok(dir, with(base, {"--crop", kCrops[i], "-o", crops.back()}));
    ranges.push_back((dir / ("s" + std::to_string(i) + ".exr")).string());
    expect_ok(dir, with(base, {"--sample-range", kRanges[i], "-o", ranges.back()}));
  }
  expect_ok(dir, with(crops, {"-o", (dir / "crops.exr").string()}));
  expect_ok(dir, with(ranges, {"-o", (dir / "ranges.exr").string()}));
  const Image whole = read_image((dir / "whole.exr").string());
  const std::pair<int64_t, int64_t> ulps = {
      max_ulps(whole, read_image((dir / "crops.exr").string())),
      max_ulps(whole, read_image((dir / "ranges.exr").string()))};
  ::testing::Test::RecordProperty("max_ulps_crops", std::to_string(ulps.first));
  ::testing::Test::RecordProperty("max_ulps_ranges", std::to_string(ulps.second));
  std::fprintf(stderr, "max ulps: crops %lld, sample ranges %lld\n",
               static_cast<long long>(ulps.first), static_cast<long long>(ulps.second));
  return ulps;
}

// Crops: each pixel comes from one part, summed as in the whole render: bit for bit. Sample
// ranges: the per-pixel double sums are associated differently ((s0..s1) + (s2..s3) ...), a
// relative difference near 1e-16, so R G B may round to the neighbouring float (1 ulp); the
// variance (sum2 - n mean^2, with cancellation) is allowed 64 ulps (about 4e-6 relative).
TEST(Farm, PathPartsMergeToTheWholeRender) {
  const auto [crops, ranges] =
      split_and_merge({"render", "scenes/glossy/glossy.gltf", "--method", "path", "--width", "40",
                       "--height", "30", "--spp", "8", "--seed", "3", "--aov", "variance", "-q"});
  EXPECT_EQ(crops, 0);
  EXPECT_LE(ranges, 64);
}

// bdpt and vcm split by sample ranges (their light paths splat anywhere: no crops; vcm's
// iterations keep their radii, taken from the sample index), distribution by both: the merged
// images equal the whole ones (measured: 0 ulps for all four).
TEST(Farm, BidirectionalAndDistributionPartsMergeToTheWholeRender) {
  for (const char* m : {"bdpt", "vcm", "distribution"}) {
    SCOPED_TRACE(m);
    const std::vector<std::string> base = {"render",   "scenes/glossy/glossy.gltf",
                                           "--method", m,
                                           "--width",  "40",
                                           "--height", "30",
                                           "--spp",    "8",
                                           "--seed",   "3",
                                           "-q"};
    if (std::string(m) == "distribution") {
      const auto [crops, ranges] = split_and_merge(with(base, {"--max-depth", "2"}));
      EXPECT_EQ(crops, 0);
      EXPECT_LE(ranges, 1);
      continue;
    }
    TempDir tmp("caustic-farm");
    const auto dir = tmp.path();
    expect_ok(dir, with(base, {"-o", (dir / "whole.exr").string()}));
    std::vector<std::string> ranges = {"merge"};
    for (size_t i = 0; i < 4; ++i) {
      ranges.push_back((dir / ("s" + std::to_string(i) + ".exr")).string());
      expect_ok(dir, with(base, {"--sample-range", kRanges[i], "-o", ranges.back()}));
    }
    expect_ok(dir, with(ranges, {"-o", (dir / "ranges.exr").string()}));
    EXPECT_LE(max_ulps(read_image((dir / "whole.exr").string()),
                       read_image((dir / "ranges.exr").string())),
              1);
  }
}

TEST(Farm, PmWithLoadedMapsEqualsTheShootingRenderAndMerges) {
  TempDir tmp("caustic-farm");
  const auto dir = tmp.path();
  const std::string scene = "scenes/veach-mis/veach-mis.gltf";
  const std::string maps = (dir / "maps.cmap").string();
  auto r = run_caustic({"maps", scene, "--photons", "20k", "--caustic-photons", "10k", "--seed",
                        "5", "--save", maps, "-q"},
                       dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<std::string> base = {"render", scene,      "--method", "pm",    "--width",
                                         "40",     "--height", "30",       "--spp", "8",
                                         "--seed", "5",        "-q"};
  r = run_caustic(with(base, {"--photons", "20k", "--caustic-photons", "10k", "-o",
                              (dir / "shot.exr").string()}),
                  dir);
  ASSERT_EQ(r.status, 0) << r.err;
  r = run_caustic(with(base, {"--load-maps", maps, "-o", (dir / "loaded.exr").string()}), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(
      max_ulps(read_image((dir / "shot.exr").string()), read_image((dir / "loaded.exr").string())),
      0);
  const auto [crops, ranges] = split_and_merge(with(base, {"--load-maps", maps}));
  EXPECT_EQ(crops, 0);
  EXPECT_LE(ranges, 1);
}

/// Runs a command that must fail with exit 2, one line on stderr naming `needle`, and no
/// `output` file.
void expect_refused(const std::vector<std::string>& args, const std::string& needle,
                    const test::fs::path& dir, const std::string& output) {
  auto r = run_caustic(args, dir);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_FALSE(test::fs::exists(output)) << output;
}

TEST(Farm, BadPartsAndMapFilesAreRefused) {
  TempDir tmp("caustic-farm");
  const auto dir = tmp.path();
  const std::string out = (dir / "out.exr").string();
  const std::vector<std::string> base = {"render",   "--method", "path",  "--width", "16",
                                         "--height", "16",       "--spp", "8",       "-q"};
  expect_refused(with(base, {"--crop", "0,0,17,8", "-o", out}), "--crop", dir, out);
  expect_refused(with(base, {"--crop", "4,4,2,8", "-o", out}), "--crop", dir, out);
  expect_refused(with(base, {"--sample-range", "5:5", "-o", out}), "--sample-range", dir, out);
  expect_refused(with(base, {"--sample-range", "6:2", "-o", out}), "--sample-range", dir, out);
  expect_refused(with(base, {"--sample-range", "0:9", "-o", out}), "--sample-range", dir, out);
  for (const char* m : {"bdpt", "vcm", "mlt"}) {  // light paths or chains roam the whole frame
    std::vector<std::string> other = base;
    other[2] = m;  // --method
    expect_refused(with(other, {"--crop", "0,0,8,8", "-o", out}), "--crop", dir, out);
    if (std::string(m) == "mlt")
      expect_refused(with(other, {"--sample-range", "0:4", "-o", out}), "--sample-range", dir, out);
  }

  auto part = [&](const std::string& name, const std::vector<std::string>& more) {
    const std::string p = (dir / name).string();
    auto r = run_caustic(with(with(base, more), {"-o", p}), dir);
    EXPECT_EQ(r.status, 0) << r.err;
    return p;
  };
  const std::string a = part("a.exr", {"--sample-range", "0:4"});
  const std::string b = part("b.exr", {"--sample-range", "4:8"});
  const std::string b2 = part("b2.exr", {"--sample-range", "3:8"});
  const std::string c = part("c.exr", {"--sample-range", "5:8"});
  const std::string other = part("o.exr", {"scenes/glossy/glossy.gltf", "--sample-range", "4:8"});
  const std::string seed = part("seed.exr", {"--seed", "1", "--sample-range", "4:8"});
  const std::string flags = part("flags.exr", {"--rr-depth", "5", "--sample-range", "4:8"});
  const std::string crop = part("crop.exr", {"--crop", "0,0,8,16"});
  expect_refused({"merge", a, "-o", out}, "at least two", dir, out);
  expect_refused({"merge", a, other, "-o", out}, "scene digest", dir, out);
  expect_refused({"merge", a, seed, "-o", out}, "seed", dir, out);
  expect_refused({"merge", a, flags, "-o", out}, "flags", dir, out);
  expect_refused({"merge", a, b2, "-o", out}, "overlap", dir, out);
  expect_refused({"merge", a, c, "-o", out}, "missing", dir, out);
  expect_refused({"merge", a, b, crop, "-o", out}, "overlap", dir, out);
  expect_refused({"merge", crop, a, b, "-o", out}, "overlap", dir, out);
  // The whole-render image is no part.
  const std::string whole = (dir / "whole.exr").string();
  ASSERT_EQ(run_caustic(with(base, {"-o", whole}), dir).status, 0);
  expect_refused({"merge", a, whole, "-o", out}, "not a partial render", dir, out);

  // Map files: another scene, another version, truncated, corrupt.
  const std::string maps = (dir / "m.cmap").string();
  ASSERT_EQ(
      run_caustic({"maps", "--photons", "5k", "--caustic-photons", "2k", "--save", maps, "-q"}, dir)
          .status,
      0);
  const std::vector<std::string> pm = {"render", "--method", "pm", "--width", "16", "--height",
                                       "16",     "--spp",    "1",  "-q",      "-o", out};
  expect_refused(with(pm, {"scenes/glossy/glossy.gltf", "--load-maps", maps}), "another scene", dir,
                 out);
  expect_refused(with(pm, {"--load-maps", maps, "--seed", "2"}), "--seed", dir, out);
  expect_refused(with(pm, {"--load-maps", maps, "--photons", "5k"}), "photon counts", dir, out);
  const std::string bytes = test::slurp(maps);
  auto variant = [&](const std::string& name, std::string content) {
    const std::string p = (dir / name).string();
    std::ofstream(p, std::ios::binary) << content;
    return p;
  };
  std::string v2 = bytes;
  v2[8] = 2;
  expect_refused(with(pm, {"--load-maps", variant("v2.cmap", v2)}), "version", dir, out);
  expect_refused(with(pm, {"--load-maps", variant("t.cmap", bytes.substr(0, bytes.size() - 40))}),
                 "truncated", dir, out);
  expect_refused(with(pm, {"--load-maps", variant("h.cmap", bytes.substr(0, 100))}), "truncated",
                 dir, out);
  std::string flipped = bytes;
  flipped[bytes.size() - 7] ^= 0x10;
  expect_refused(with(pm, {"--load-maps", variant("x.cmap", flipped)}), "corrupt", dir, out);
  expect_refused(with(pm, {"--load-maps", a}), "not a caustic photon-map file", dir, out);
}

/// Renders `base` (progressive pm with --passes 4) whole and as the pass ranges 0:1, 1:3, 3:4
/// (separate processes), merges them (in shuffled order) and returns the largest ulp
/// difference against the whole image.
int64_t pass_ranges_merged(const std::vector<std::string>& base) {
  TempDir tmp("caustic-farm");
  const auto dir = tmp.path();
  expect_ok(dir, with(base, {"-o", (dir / "whole.exr").string()}));
  std::vector<std::string> merge = {"merge"};
  for (const std::string range : {"1:3", "3:4", "0:1"}) {
    merge.push_back((dir / ("p" + range.substr(0, 1) + ".exr")).string());
    expect_ok(dir, with(base, {"--pass-range", range, "-o", merge.back()}));
  }
  expect_ok(dir, with(merge, {"-o", (dir / "merged.exr").string()}));
  const int64_t ulps =
      max_ulps(read_image((dir / "whole.exr").string()), read_image((dir / "merged.exr").string()));
  std::fprintf(stderr, "max ulps: pass ranges %lld\n", static_cast<long long>(ulps));
  return ulps;
}

// Pass ranges: each pass is seeded and its radii set from its index alone, and pass i holds
// samples [i spp, (i + 1) spp) of the whole render's running sum, so the merge is that of
// sample ranges: the double sums are associated differently, R G B may round to the
// neighbouring float (1 ulp); the variance layer (cancellation) is allowed 64 ulps.
TEST(Farm, ProgressivePmPassRangesMergeToTheWholeRender) {
  const std::vector<std::string> size = {
      "--width",   "40",  "--height",          "30", "--spp", "2", "-q", "--passes", "4",
      "--photons", "20k", "--caustic-photons", "10k"};
  const int64_t pm = pass_ranges_merged(
      with({"render", "scenes/veach-mis/veach-mis.gltf", "--method", "pm", "--seed", "5"}, size));
  RecordProperty("max_ulps_pm", std::to_string(pm));
  EXPECT_LE(pm, 1);
  const int64_t direct = pass_ranges_merged(with({"render", "scenes/glossy/glossy.gltf", "--method",
                                                  "pm-direct", "--seed", "7", "--aov", "variance"},
                                                 size));
  RecordProperty("max_ulps_pm_direct", std::to_string(direct));
  EXPECT_LE(direct, 64);
}

TEST(Farm, BadPassRangesAreRefused) {
  TempDir tmp("caustic-farm");
  const auto dir = tmp.path();
  const std::string out = (dir / "out.exr").string();
  const std::vector<std::string> base = {
      "render", "--method",  "pm", "--width",           "16", "--height", "16", "--spp",
      "1",      "--photons", "5k", "--caustic-photons", "2k", "-q"};
  const std::vector<std::string> four = with(base, {"--passes", "4"});
  expect_refused(with(four, {"--pass-range", "2:2", "-o", out}), "--pass-range", dir, out);
  expect_refused(with(four, {"--pass-range", "3:1", "-o", out}), "B must exceed A", dir, out);
  expect_refused(with(four, {"--pass-range", "2:5", "-o", out}), "goes past --passes 4", dir, out);
  expect_refused(with(four, {"--pass-range", "1", "-o", out}), "expected A:B", dir, out);
  expect_refused(with(base, {"--pass-range", "0:1", "-o", out}), "needs --passes", dir, out);
  expect_refused(with(four, {"--sample-range", "0:1", "-o", out}), "--pass-range", dir, out);
  expect_refused(with(four, {"--pass-range", "0:1", "--time", "1", "-o", out}), "--time", dir, out);
  expect_refused({"render", "--method", "path", "--pass-range", "0:1", "-o", out}, "--pass-range",
                 dir, out);
  // sppm: a pass's radius and flux follow from the pixel's earlier passes.
  expect_refused({"render", "--method", "sppm", "--passes", "4", "--pass-range", "1:2", "-o", out},
                 "sppm's passes are not independent", dir, out);
  expect_refused({"render", "--method", "sppm", "--spp", "4", "--sample-range", "0:2", "-o", out},
                 "sppm", dir, out);

  auto part = [&](const std::string& name, const std::vector<std::string>& args) {
    const std::string p = (dir / name).string();
    auto r = run_caustic(with(args, {"-o", p}), dir);
    EXPECT_EQ(r.status, 0) << r.err;
    return p;
  };
  const std::string a = part("a.exr", with(four, {"--pass-range", "0:2"}));
  const std::string c = part("c.exr", with(four, {"--pass-range", "3:4"}));
  const std::string b2 = part("b2.exr", with(four, {"--pass-range", "1:4"}));
  const std::string other = part("o.exr", with(base, {"--passes", "5", "--pass-range", "2:5"}));
  expect_refused({"merge", a, c, "-o", out}, "passes 2:3 of crop 0,0,16,16 are missing", dir, out);
  expect_refused({"merge", a, b2, "-o", out}, "overlap: passes 0:2 and passes 1:4", dir, out);
  expect_refused({"merge", a, other, "-o", out}, "photon passes", dir, out);
}

}  // namespace
}  // namespace caustic
