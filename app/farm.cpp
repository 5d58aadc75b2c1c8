#include "app/farm.h"

#include <algorithm>
#include <sstream>
#include <vector>

#include "app/common.h"
#include "core/digest.h"
#include "passes/lightmap.h"

namespace caustic::app {

using cli::UsageError;

namespace {

std::vector<long long> numbers(const std::string& flag, const std::string& text, char sep,
                               size_t want) {
  std::vector<long long> v;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, sep);) {
    try {
      size_t used = 0;
      v.push_back(std::stoll(item, &used));
      if (used != item.size() || item.empty()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      v.clear();
      break;
    }
  }
  if (v.size() != want || std::any_of(v.begin(), v.end(), [](long long x) { return x < 0; }))
    throw UsageError(flag + ": expected " + (want == 4 ? "x0,y0,x1,y1" : "A:B") +
                     " (non-negative integers), got '" + text + "'");
  return v;
}

/// --pass-range A:B: photon passes A..B-1 (0-based) of --passes, for progressive pm only.
void parse_pass_range(const std::string& text, RenderOptions& options) {
  if (options.method == Method::Sppm)
    throw UsageError(
        "--pass-range: sppm's passes are not independent (each pass's radius and flux depend "
        "on the photons the pixel gathered in the earlier passes), so they cannot run apart");
  if (options.method != Method::Pm && options.method != Method::PmDirect)
    throw UsageError("--pass-range applies to --method pm and pm-direct with --passes only");
  const auto v = numbers("--pass-range", text, ':', 2);
  if (options.passes < 2)
    throw UsageError("--pass-range needs --passes N, N >= 2 (the passes of the whole render)");
  if (v[1] <= v[0])
    throw UsageError("--pass-range: B must exceed A (passes A to B-1), got '" + text + "'");
  if (static_cast<uint64_t>(v[1]) > options.passes)
    throw UsageError("--pass-range: " + text + " goes past --passes " +
                     std::to_string(options.passes) + " (the whole render's photon passes)");
  options.pass_begin = static_cast<uint64_t>(v[0]);
  options.pass_end = static_cast<uint64_t>(v[1]);
}

/// --crop x0,y0,x1,y1 (`c`), for the methods that can render one.
void parse_crop(const std::string& c, RenderOptions& options) {
  const auto v = numbers("--crop", c, ',', 4);
  if (v[2] <= v[0] || v[3] <= v[1])
    throw UsageError("--crop: x1 must exceed x0 and y1 exceed y0, got '" + c + "'");
  options.crop = {static_cast<int>(std::min<long long>(v[0], kMaxImageSide + 1)),
                  static_cast<int>(std::min<long long>(v[1], kMaxImageSide + 1)),
                  static_cast<int>(std::min<long long>(v[2], kMaxImageSide + 1)),
                  static_cast<int>(std::min<long long>(v[3], kMaxImageSide + 1))};
  if (options.method == Method::Light || options.method == Method::Bdpt ||
      options.method == Method::Vcm)
    throw UsageError("--crop: " + std::string(method_name(options.method)) +
                     " splats light paths anywhere in the frame; use --sample-range");
  if (options.method == Method::Mlt)
    throw UsageError("--crop: mlt's Markov chains roam the whole frame");
}

/// --sample-range A:B (`r`), for the methods whose samples run apart.
void parse_sample_range(const std::string& r, RenderOptions& options) {
  if (options.method == Method::Mlt)
    throw UsageError("--sample-range: mlt's Markov chains are not split by samples");
  const auto v = numbers("--sample-range", r, ':', 2);
  if (v[1] <= v[0])
    throw UsageError("--sample-range: B must exceed A (samples A to B-1), got '" + r + "'");
  if (static_cast<uint64_t>(v[1]) > options.spp)
    throw UsageError("--sample-range: " + r + " goes past --spp " + std::to_string(options.spp) +
                     " (the whole render's samples per pixel)");
  options.sample_begin = static_cast<uint64_t>(v[0]);
  options.sample_end = static_cast<uint64_t>(v[1]);
  if (options.method == Method::Sppm)
    throw UsageError(
        "--sample-range: sppm's samples of a pixel share its statistics (N, tau, R) from "
        "pass to pass, so they cannot run apart");
  if (options.passes > 1)
    throw UsageError(
        "--sample-range: a render in photon passes (--passes above 1) splits by --pass-range");
}

}  // namespace

void parse_partial_flags(const cli::Args& args, RenderOptions& options) {
  if (auto c = args.get("--crop")) parse_crop(*c, options);
  if (auto r = args.get("--sample-range")) parse_sample_range(*r, options);
  if (auto r = args.get("--pass-range")) parse_pass_range(*r, options);
  if (options.partial()) {
    if (args.has("--time"))
      throw UsageError("--crop, --sample-range and --pass-range need --spp, not --time");
    const FilmLayers& l = options.layers;
    if (l.albedo || l.normal || l.depth || l.any_component())
      throw UsageError("--aov: a partial render (--crop, --sample-range) keeps only variance");
  }
}

void check_crop(const RenderOptions& o, int width, int height) {
  const PixelWindow& c = o.crop;
  if (c.empty()) return;
  if (c.x1 > width || c.y1 > height)
    throw UsageError("--crop: " + std::to_string(c.x0) + "," + std::to_string(c.y0) + "," +
                     std::to_string(c.x1) + "," + std::to_string(c.y1) + " lies outside the " +
                     std::to_string(width) + " x " + std::to_string(height) + " frame");
}

void load_maps_flag(const cli::Args& args, const Scene& scene, RenderOptions& options) {
  const auto file = args.get("--load-maps");
  if (!file) return;
  if (!uses_photon_maps(options.method))
    throw UsageError("--load-maps applies to --method pm, pm-direct or lightmap only");
  for (const char* f : {"--photons", "--caustic-photons", "--shadow-photons"})
    if (args.has(f))
      throw UsageError(
          std::string("--load-maps: the map file fixes the photon counts; leave out ") + f);
  std::shared_ptr<MapFile> m;
  try {
    m = std::make_shared<MapFile>(read_map_file(*file));
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string("--load-maps: ") + e.what());
  }
  const uint64_t here = scene_digest(scene.data(), false);
  if (m->scene != here)
    throw UsageError("--load-maps: " + *file + ": shot from another scene (digest " +
                     hex64(m->scene) + "; this scene's is " + hex64(here) + ")");
  auto mismatch = [&](const std::string& flag, const std::string& theirs, const std::string& ours) {
    if (theirs != ours)
      throw UsageError("--load-maps: " + *file + ": shot with " + flag + " " + theirs +
                       "; this render uses " + ours + " (render with the maps' value)");
  };
  mismatch("--seed", std::to_string(m->shoot.seed), std::to_string(options.seed));
  mismatch("--sampler", std::string(sampler_kind_name(m->shoot.sampler)),
           std::string(sampler_kind_name(options.sampler)));
  mismatch("--max-depth", std::to_string(m->shoot.max_depth), std::to_string(options.max_depth));
  const ShootOptions plain;
  if (m->shoot.termination != plain.termination || m->shoot.max_emitted != plain.max_emitted ||
      m->shoot.max_stored_per_path != plain.max_stored_per_path)
    throw UsageError("--load-maps: " + *file +
                     ": shot with --termination or --max-emitted other than render's (rr, 0)");
  options.pm.global_photons = m->shoot.global_photons;
  options.pm.caustic_photons = m->shoot.caustic_photons;
  options.pm.shadow_photons = m->shoot.shadow_photons;
  options.pm.loaded_maps = std::move(m);
}

void check_loaded_maps(const std::string& file, const RenderOptions& o) {
  const MapFile* m = o.pm.loaded_maps.get();
  if (!m) return;
  auto need = [&](bool used, uint64_t target, const char* name, const char* flag) {
    if (used && target == 0)
      throw UsageError("--load-maps: " + file + " holds no " + name +
                       " map, which this render uses (shoot it with caustic maps " + flag + ")");
  };
  need(o.pm.global_map, m->shoot.global_photons, "global", "--photons");
  need(o.pm.caustic_map, m->shoot.caustic_photons, "caustic", "--caustic-photons");
  need(o.pm.shadow_map, m->shoot.shadow_photons, "shadow", "--shadow-photons");
  if (wants_lightmaps(o.method, o.pm))
    throw UsageError(
        "--load-maps: lightmaps cannot be baked from a map file (it holds no hit "
        "records); use --lightmaps off and --gather-source photons");
}

std::string image_flags_text(const cli::Args& args, const RenderOptions& options) {
  static const char* kSkip[] = {"--output",    "--preview", "--stats",        "--threads",
                                "--quiet",     "--crop",    "--sample-range", "--pass-range",
                                "--load-maps", "--seed",    "--method"};
  std::vector<std::string> items;
  for (std::string_view name : render_flag_names()) {
    if (std::find(std::begin(kSkip), std::end(kSkip), name) != std::end(kSkip)) continue;
    if (auto v = args.get(std::string(name))) items.push_back(std::string(name) + "=" + *v);
  }
  if (options.pm.loaded_maps)
    items.push_back("--load-maps=" + hex64(options.pm.loaded_maps->checksum));
  std::sort(items.begin(), items.end());
  std::string s;
  for (const std::string& i : items) s += (s.empty() ? "" : " ") + i;
  return s;
}

PartialInfo partial_info(const cli::Args& args, const Scene& scene, const RenderOptions& o,
                         int width, int height, double splat_paths) {
  PartialInfo p;
  p.width = width;
  p.height = height;
  const PixelWindow w = o.crop.empty() ? PixelWindow{0, 0, width, height} : o.crop;
  p.x0 = w.x0;
  p.y0 = w.y0;
  p.x1 = w.x1;
  p.y1 = w.y1;
  p.sample_begin = o.sample_end > 0 ? o.sample_begin : 0;
  p.sample_end = o.sample_end > 0 ? o.sample_end : o.spp;
  p.samples_total = o.spp;
  if ((o.method == Method::Pm || o.method == Method::PmDirect) && o.passes > 1) {
    // Progressive pm: pass i renders samples [i spp, (i + 1) spp) of passes x spp.
    p.passes_total = o.passes;
    p.pass_begin = o.pass_end > 0 ? o.pass_begin : 0;
    p.pass_end = o.pass_end > 0 ? o.pass_end : o.passes;
    p.sample_begin = p.pass_begin * o.spp;
    p.sample_end = p.pass_end * o.spp;
    p.samples_total = p.passes_total * o.spp;
  }
  p.scene = hex64(scene_digest(scene.data(), true));
  p.method = std::string(method_name(o.method));
  p.seed = o.seed;
  p.flags = image_flags_text(args, o);
  p.splat_paths = splat_paths;
  p.variance = o.layers.variance;
  return p;
}

}  // namespace caustic::app
