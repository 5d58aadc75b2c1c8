// caustic compare A B: how two images differ (MSE, relative MSE, the mean of each, the largest
// differences), with a false-colour difference image. B is the reference of the relative MSE.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app/common.h"
#include "core/image_io.h"

namespace caustic::app {

using cli::UsageError;

namespace {

Image read_or_usage(const std::string& path) {
  try {
    return read_image(path);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
}

struct PixelDifference {
  int x, y;
  Color a, b;
  float size;  // |luminance(a) - luminance(b)|
};

struct CompareResult {
  double mse = 0, relative_mse = 0;
  Color mean_a, mean_b;
  uint64_t pixels = 0, skipped = 0;      // pixels compared, non-finite ones left out
  std::vector<PixelDifference> largest;  // the largest differences, largest first
  float scale = 0;                       // |difference| shown at full colour
};

CompareResult compare_images(const Image& a, const Image& b, size_t count) {
  CompareResult r;
  double sa[3] = {0, 0, 0}, sb[3] = {0, 0, 0};
  std::vector<PixelDifference> all;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const Color ca = a.rgb(x, y), cb = b.rgb(x, y);
      if (!is_finite(ca) || !is_finite(cb)) {
        ++r.skipped;
        continue;
      }
      ++r.pixels;
      for (int c = 0; c < 3; ++c) {
        const double d = double(ca[c]) - double(cb[c]);
        r.mse += d * d;
        r.relative_mse += d * d / (double(cb[c]) * cb[c] + 0.01);
        sa[c] += ca[c];
        sb[c] += cb[c];
      }
      all.push_back({x, y, ca, cb, std::fabs(luminance(ca) - luminance(cb))});
    }
  const double n = double(std::max<uint64_t>(r.pixels, 1));
  r.mse /= 3 * n;
  r.relative_mse /= 3 * n;
  for (int c = 0; c < 3; ++c) r.mean_a[c] = float(sa[c] / n), r.mean_b[c] = float(sb[c] / n);
  auto larger = [](const PixelDifference& p, const PixelDifference& q) { return p.size > q.size; };
  if (!all.empty()) {  // full colour at the 99th percentile, so that a few outliers do not hide the
                       // rest
    const size_t at = std::min(all.size() - 1, size_t(0.01 * double(all.size())));
    std::nth_element(all.begin(), all.begin() + long(at), all.end(), larger);
    r.scale = all[at].size;
  }
  const size_t k = std::min(count, all.size());
  std::partial_sort(all.begin(), all.begin() + long(k), all.end(), larger);
  r.largest.assign(all.begin(), all.begin() + long(k));
  if (!(r.scale > 0)) r.scale = r.largest.empty() ? 1.0f : std::max(r.largest[0].size, 1e-30f);
  return r;
}

/// Signed luminance difference A - B in false colour: red where A is brighter, blue where it
/// is darker, black where they agree; full colour at `scale`.
Image difference_image(const Image& a, const Image& b, float scale) {
  Image out;
  out.width = a.width;
  out.height = a.height;
  out.channels = {"R", "G", "B"};
  out.pixels.resize(size_t(a.width) * size_t(a.height) * 3);
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const Color ca = a.rgb(x, y), cb = b.rgb(x, y);
      float t = is_finite(ca) && is_finite(cb) ? (luminance(ca) - luminance(cb)) / scale : 0.0f;
      t = std::clamp(t, -1.0f, 1.0f);
      const Color c = t >= 0 ? Color(t, 0.25f * t * t, 0) : Color(0, 0.25f * t * t, -t);
      float* px = &out.pixels[(size_t(y) * size_t(a.width) + size_t(x)) * 3];
      px[0] = c.x, px[1] = c.y, px[2] = c.z;
    }
  return out;
}

std::string rgb_text(Color c) {
  char b[160];
  std::snprintf(b, sizeof b, "%.6g %.6g %.6g (luminance %.6g)", c.x, c.y, c.z, luminance(c));
  return b;
}

std::string report_text(const std::string& pa, const std::string& pb, const Image& a,
                        const CompareResult& r) {
  std::string s = "compare: " + pa + " against " + pb + ", " + std::to_string(a.width) + " x " +
                  std::to_string(a.height) + " px, " + std::to_string(r.pixels) +
                  " pixels compared";
  if (r.skipped) s += " (" + std::to_string(r.skipped) + " with non-finite values left out)";
  char b[512];
  std::snprintf(b, sizeof b,
                "\n  mean of A: %s\n  mean of B: %s\n  MSE: %.6g (squared units of the images, "
                "e.g. (W m^-2 sr^-1)^2)\n  relative MSE: %.6g (mean of (A - B)^2 / (B^2 + "
                "0.01) over pixels and channels)\n  largest differences (luminance |A - B|):\n",
                rgb_text(r.mean_a).c_str(), rgb_text(r.mean_b).c_str(), r.mse, r.relative_mse);
  s += b;
  for (const PixelDifference& d : r.largest) {
    std::snprintf(b, sizeof b, "    (%d, %d): %.6g; A %.6g %.6g %.6g, B %.6g %.6g %.6g\n", d.x, d.y,
                  d.size, d.a.x, d.a.y, d.a.z, d.b.x, d.b.y, d.b.z);
    s += b;
  }
  return s;
}

}  // namespace

std::vector<std::string_view> compare_flag_names() { return {"--out", "--stats"}; }

int cmd_compare(const std::vector<std::string>& argv) {
  const auto specs = command_flags("compare", compare_flag_names());
  cli::Args args(specs, argv, 2);
  if (args.flag("--help")) {
    std::fputs(cli::format_help("caustic compare A B [--out DIFF.png] [--stats OUT.json]",
                                "Prints how image A differs from image B (the reference): MSE, "
                                "relative MSE, the mean of\neach and the largest differences; "
                                "--out writes a false-colour difference image (red:\nA "
                                "brighter, blue: A darker). Any format caustic reads.",
                                specs)
                   .c_str(),
               stdout);
    return 0;
  }
  if (args.positionals().size() != 2) throw UsageError("compare: expected two images, A and B");
  const std::string pa = args.positionals()[0], pb = args.positionals()[1];
  auto out = args.get("--out");
  if (out) check_image_destination("--out", *out);
  auto stats_path = args.get("--stats");
  if (stats_path) check_writable_destination("--stats", *stats_path, ".json");
  const Image a = read_or_usage(pa), b = read_or_usage(pb);
  if (a.channels.size() < 3 || b.channels.size() < 3)
    throw UsageError("compare: " + (a.channels.size() < 3 ? pa : pb) + " has no R G B channels");
  if (a.width != b.width || a.height != b.height)
    throw UsageError("compare: " + pa + " is " + std::to_string(a.width) + " x " +
                     std::to_string(a.height) + " px but " + pb + " is " + std::to_string(b.width) +
                     " x " + std::to_string(b.height));
  const CompareResult r = compare_images(a, b, 5);
  std::fputs(report_text(pa, pb, a, r).c_str(), stdout);
  if (out) write_image(*out, difference_image(a, b, r.scale));
  if (stats_path) {
    Stats s;
    s.add_text("a", pa);
    s.add_text("b", pb);
    s.add("mse", r.mse, "(image units)^2", "MSE");
    s.add("relative_mse", r.relative_mse, "", "relative MSE");
    for (int c = 0; c < 3; ++c) {
      s.add(std::string("mean_a.") + "RGB"[c], r.mean_a[c], "image units");
      s.add(std::string("mean_b.") + "RGB"[c], r.mean_b[c], "image units");
    }
    s.add("largest_difference", r.largest.empty() ? 0 : r.largest[0].size, "image units");
    s.add("difference_scale", r.scale, "image units", "|A - B| at full colour");
    s.write_json(*stats_path);
  }
  return 0;
}

}  // namespace caustic::app
