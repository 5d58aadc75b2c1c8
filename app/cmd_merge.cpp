// caustic merge: the partial EXRs of a split render (crops, sample or pass ranges) into the
// image the whole render makes, after checking that they belong together and cover the frame
// and every sample exactly once (docs/farm.md).
#include <algorithm>
#include <cstdio>
#include <map>
#include <tuple>

#include "app/common.h"
#include "core/image_io.h"
#include "core/partial.h"
#include "core/version.h"

namespace caustic::app {

using cli::UsageError;

namespace {

std::string range_text(uint64_t a, uint64_t b) {
  return std::to_string(a) + ":" + std::to_string(b);
}

std::string crop_text(const PartialInfo& p) {
  return std::to_string(p.x0) + "," + std::to_string(p.y0) + "," + std::to_string(p.x1) + "," +
         std::to_string(p.y1);
}

/// Usage error unless `b` belongs to the same render as `a`.
void check_same(const std::string& fa, const PartialInfo& a, const std::string& fb,
                const PartialInfo& b) {
  auto differ = [&](const std::string& what, const std::string& va, const std::string& vb) {
    if (va != vb)
      throw UsageError("merge: " + fb + " is not a part of the render of " + fa + ": " + what +
                       " " + vb + " against " + va);
  };
  differ("scene digest", a.scene, b.scene);
  differ("method", a.method, b.method);
  differ("seed", std::to_string(a.seed), std::to_string(b.seed));
  differ("frame", std::to_string(a.width) + "x" + std::to_string(a.height),
         std::to_string(b.width) + "x" + std::to_string(b.height));
  differ("photon passes", std::to_string(a.passes_total), std::to_string(b.passes_total));
  differ("samples per pixel", std::to_string(a.samples_total), std::to_string(b.samples_total));
  differ("flags '", a.flags + "'", b.flags + "'");
  differ("variance layer", a.variance ? "on" : "off", b.variance ? "on" : "off");
}

/// The parts, each read and checked to belong to the render of the first.
std::vector<Partial> read_parts(const std::vector<std::string>& files) {
  std::vector<Partial> parts;
  for (const std::string& f : files) {
    try {
      parts.push_back(read_partial_exr(f));
    } catch (const std::runtime_error& e) {
      throw UsageError(std::string("merge: ") + e.what());
    }
    if (parts.size() > 1) check_same(files[0], parts[0].info, f, parts.back().info);
  }
  return parts;
}

/// The parts (indices) of each crop (y0, x0, y1, x1), in sample order.
using Crops = std::map<std::tuple<int, int, int, int>, std::vector<size_t>>;
Crops crops_of(const std::vector<Partial>& parts) {
  Crops crops;
  for (size_t i = 0; i < parts.size(); ++i) {
    const PartialInfo& p = parts[i].info;
    crops[{p.y0, p.x0, p.y1, p.x1}].push_back(i);
  }
  for (auto& [key, list] : crops)
    std::sort(list.begin(), list.end(), [&](size_t a, size_t b) {
      return parts[a].info.sample_begin < parts[b].info.sample_begin;
    });
  return crops;
}

/// Usage error unless the parts of each crop cover its samples [0, total) once. Ranges are
/// named as the parts split them: photon passes for progressive pm (pass i holds samples
/// [i n, (i + 1) n)), else samples.
void check_samples(const Crops& crops, const std::vector<Partial>& parts,
                   const std::vector<std::string>& files) {
  const PartialInfo& first = parts[0].info;
  const uint64_t per_pass = first.passes_total > 0 ? first.samples_total / first.passes_total : 0;
  auto span = [&](uint64_t a, uint64_t b) {
    return per_pass > 0 ? "passes " + range_text(a / per_pass, b / per_pass)
                        : "samples " + range_text(a, b);
  };
  for (const auto& [key, list] : crops) {
    uint64_t next = 0;
    size_t prev = list[0];
    for (size_t i : list) {
      const PartialInfo& p = parts[i].info;
      if (p.sample_begin < next)
        throw UsageError("merge: " + files[prev] + " and " + files[i] +
                         " overlap: " + span(parts[prev].info.sample_begin, next) + " and " +
                         span(p.sample_begin, p.sample_end) + " of crop " + crop_text(p));
      if (p.sample_begin > next)
        throw UsageError("merge: " + span(next, p.sample_begin) + " of crop " + crop_text(p) +
                         " are missing (no part renders them)");
      next = p.sample_end;
      prev = i;
    }
    if (next != first.samples_total)
      throw UsageError("merge: " + span(next, first.samples_total) + " of crop " +
                       crop_text(parts[prev].info) + " are missing (no part renders them)");
  }
}

/// Usage error unless the crops tile the frame: no two overlap and together they cover it.
void check_tiling(const Crops& crops, const std::vector<Partial>& parts,
                  const std::vector<std::string>& files) {
  const PartialInfo& first = parts[0].info;
  uint64_t area = 0;
  for (auto a = crops.begin(); a != crops.end(); ++a) {
    const PartialInfo& pa = parts[a->second[0]].info;
    area += static_cast<uint64_t>(pa.x1 - pa.x0) * (pa.y1 - pa.y0);
    for (auto b = std::next(a); b != crops.end(); ++b) {
      const PartialInfo& pb = parts[b->second[0]].info;
      if (pa.x0 < pb.x1 && pb.x0 < pa.x1 && pa.y0 < pb.y1 && pb.y0 < pa.y1)
        throw UsageError("merge: crops " + crop_text(pa) + " (" + files[a->second[0]] + ") and " +
                         crop_text(pb) + " (" + files[b->second[0]] + ") overlap");
    }
  }
  const uint64_t frame = static_cast<uint64_t>(first.width) * first.height;
  if (area != frame)
    throw UsageError("merge: the crops cover " + std::to_string(area) + " of the frame's " +
                     std::to_string(frame) + " pixels; some are missing");
}

/// The whole render's film: every part's accumulators added, crop by crop in sample order (the
/// sums do not depend on the order of the command line), with the splat scale of one crop's
/// parts.
Film merged_film(const Crops& crops, const std::vector<Partial>& parts) {
  const PartialInfo& first = parts[0].info;
  FilmLayers layers;
  layers.variance = first.variance;
  Film film(first.width, first.height, layers);
  double splat_paths = 0;
  for (size_t i : crops.begin()->second) splat_paths += parts[i].info.splat_paths;
  for (const auto& [key, list] : crops)
    for (size_t i : list) {
      const Partial& part = parts[i];
      const PartialInfo& p = part.info;
      const int w = p.x1 - p.x0;
      for (int y = p.y0; y < p.y1; ++y)
        for (int x = p.x0; x < p.x1; ++x)
          film.add_pixel(x, y, part.pixels[static_cast<size_t>(y - p.y0) * w + (x - p.x0)]);
    }
  if (splat_paths > 0) film.set_splat_scale(splat_paths);
  return film;
}

}  // namespace

std::vector<std::string_view> merge_flag_names() { return {"--output", "--quiet"}; }

int cmd_merge(const std::vector<std::string>& argv) {
  const auto specs = command_flags("merge", merge_flag_names());
  cli::Args args(specs, argv, 1000000);
  if (args.flag("--help")) {
    std::fputs(cli::format_help("caustic merge PART.exr PART.exr ... [-o OUT.exr]",
                                "Merges the partial EXRs of a split render (caustic render --crop, "
                                "--sample-range\nor --pass-range) into the image the whole render "
                                "makes.",
                                specs)
                   .c_str(),
               stdout);
    return 0;
  }
  const std::vector<std::string>& files = args.positionals();
  if (files.size() < 2)
    throw UsageError("merge: expected at least two partial renders, got " +
                     std::to_string(files.size()) + " (one part is not a split render)");
  const std::string output = args.text("--output", "merged.exr");
  check_image_destination("--output", output);

  const std::vector<Partial> parts = read_parts(files);
  const PartialInfo& first = parts[0].info;
  const Crops crops = crops_of(parts);
  check_samples(crops, parts, files);
  check_tiling(crops, parts, files);
  Film film = merged_film(crops, parts);
  Image image = film.develop();
  // What made it, as a whole render's image records it (caustic inspect prints it); the parts
  // name their scene by its digest.
  image.metadata = {{"caustic:version", version_string()},
                    {"caustic:command", command_line("merge", argv)},
                    {"caustic:method", first.method},
                    {"caustic:seed", std::to_string(first.seed)},
                    {"caustic:spp", std::to_string(first.samples_total)},
                    {"caustic:scene_digest", first.scene},
                    {"caustic:flags", first.flags},
                    {"caustic:parts", std::to_string(parts.size())}};
  if (first.passes_total > 0)  // as a whole render in photon passes records them
    image.metadata.emplace_back("caustic:photon_passes", std::to_string(first.passes_total));
  write_image(output, image);
  if (!args.flag("--quiet"))
    std::fprintf(stderr, "merge: %zu parts (%zu crops) of a %d x %d %s render, %llu spp -> %s\n",
                 parts.size(), crops.size(), first.width, first.height, first.method.c_str(),
                 static_cast<unsigned long long>(first.samples_total), output.c_str());
  return 0;
}

}  // namespace caustic::app
