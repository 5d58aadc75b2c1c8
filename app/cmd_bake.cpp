// caustic bake: shoot the global photon map into lightmaps and write a copy of the scene with
// them attached (TEXCOORD_1 + images), for real-time engines. See docs/lightmaps.md.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "app/common.h"
#include "core/image_io.h"
#include "lightmaps/lightmap.h"
#include "passes/lightmap.h"
#include "photon/shoot.h"
#include "scenes/bake_writer.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::FlagSpec;
using cli::UsageError;
namespace fs = std::filesystem;

namespace {

std::vector<FlagSpec> bake_flags() {
  std::vector<FlagSpec> flags = {
      {"--output", "-o", "OUT.gltf",
       "the baked scene; lightmap images are written beside it (default: baked.gltf)"},
      {"--photons", "", "N",
       "photons stored in the global map and baked, 1..2^31 (default: 1000000)"},
      {"--max-depth", "", "D", "surface hits per photon path, 1..100000 (default: 1024)"},
      {"--sampler", "", "NAME",
       "photon emission sequence: independent | stratified | halton | hammersley | sobol (default: "
       "sobol)"},
      {"--seed", "", "S", "random seed (default: 0)"},
      {"--threads", "", "T", "worker threads, 0 = one per core (default: 0)"},
      traversal_flag(),
      {"--stats", "", "OUT.json", "also write the run's statistics as JSON"},
      {"--quiet", "-q", "", "no progress bars"},
      {"--help", "-h", "", "print this help"},
  };
  for (FlagSpec f : lightmap_flags(default_render_lightmap().filter_radius))
    flags.insert(flags.end() - 3, f);
  return flags;
}

/// R G B of the front full irradiance divided by pi and by `scale`: the PNG engines read.
Image png_image(const Lightmaps& maps, size_t mesh, float& scale) {
  const LightmapGrid& g = maps.grids()[mesh];
  float peak = 0;
  for (size_t t = 0; t < g.area.size(); ++t)
    peak = std::max(peak, max_component(g.value[0][t]) * kInvPi);
  scale = peak > 0 && std::isfinite(peak) ? peak : 1.0f;
  Image im;
  im.width = g.width;
  im.height = g.height;
  im.channels = {"R", "G", "B"};
  im.pixels.resize(g.area.size() * 3);
  for (size_t t = 0; t < g.area.size(); ++t)
    for (int c = 0; c < 3; ++c) im.pixels[t * 3 + size_t(c)] = g.value[0][t][c] * kInvPi / scale;
  return im;
}

}  // namespace

int cmd_bake(const std::vector<std::string>& argv) {
  const auto specs = bake_flags();
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(
        cli::format_help(
            "caustic bake [SCENE] -o OUT.gltf [options]",
            "Shoots the global photon map of SCENE into one lightmap per mesh and writes a copy\n"
            "of the scene with the lightmaps attached (TEXCOORD_1, PNG + EXR images).",
            specs)
            .c_str(),
        stdout);
    return 0;
  }
  ShootOptions shoot;
  shoot.global_photons = static_cast<uint64_t>(args.integer("--photons", 1000000, 1, 1LL << 31));
  shoot.max_depth = static_cast<int>((args.integer("--max-depth", -1, -1, kMaxPathDepth) == -1
                                          ? kMaxPathDepth
                                          : args.integer("--max-depth", -1, -1, kMaxPathDepth)));
  shoot.sampler = parse_choice("--sampler", args.text("--sampler", "sobol"), parse_sampler_kind);
  shoot.seed = args.unsigned_integer("--seed", 0);
  shoot.quiet = args.flag("--quiet");
  shoot.record_hits = true;
  const LightmapOptions lo = parse_lightmap_options(args, default_render_lightmap().filter_radius);
  const long long threads = args.integer("--threads", 0, 0, 1024);
  const Traversal traversal = parse_traversal_flag(args);
  const std::string output = args.text("--output", "baked.gltf");
  check_writable_destination("--output", output, ".gltf");
  auto stats_path = args.get("--stats");
  if (stats_path) check_writable_destination("--stats", *stats_path, ".json");

  const std::string scene_path =
      args.positionals().empty() ? default_scene() : args.positionals()[0];
  Stats stats;
  Timer load_timer;
  Scene scene(load_gltf(scene_path), traversal);
  stats.add_seconds("load", load_timer.seconds());
  if (scene.lights().empty())
    std::fprintf(stderr,
                 "caustic: warning: %s: the scene has no light of non-zero power; the lightmaps "
                 "will be black\n",
                 scene_path.c_str());
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? static_cast<size_t>(threads)
                                          : static_cast<size_t>(tbb::info::default_concurrency()));

  Lightmaps maps =
      prepare_lightmaps(scene.data(), lo, stats, shoot.quiet);  // texel areas before tracing
  ShootResult shot = shoot_photons(scene, shoot);
  if (!shot.global.note.empty())
    std::fprintf(stderr, "caustic: note: %s\n", shot.global.note.c_str());
  stats.add_seconds("photons: global", shot.global.seconds);
  bake_lightmaps(maps, shot.global, stats);

  Timer write_timer;
  const fs::path dir = fs::path(output).parent_path();
  BakeOutput out;
  const LightmapAtlas& atlas = maps.atlas();
  out.tri_uv1.resize(atlas.tri_texel.size());
  for (size_t i = 0; i < atlas.tri_texel.size(); ++i) {
    const MeshAtlas& m = atlas.meshes[atlas.tri_mesh[i]];
    if (atlas.tri_chart[i] == kNoChart || m.width == 0) continue;  // no texels: no TEXCOORD_1
    for (int k = 0; k < 3; ++k)
      out.tri_uv1[i][size_t(k)] = {atlas.tri_texel[i][size_t(k)].x / float(m.width),
                                   atlas.tri_texel[i][size_t(k)].y / float(m.height)};
  }
  for (size_t m = 0; m < atlas.meshes.size(); ++m) {
    BakedLightmap lm;  // empty for a mesh with no texels (all mirror or glass)
    if (atlas.meshes[m].width > 0) {
      const std::string stem = lightmap_file_stem(m, atlas.meshes[m].name);
      lm.png = stem + ".png";
      lm.exr = stem + ".exr";
      write_exr((dir / lm.exr).string(), maps.image(m));
      write_png((dir / lm.png).string(), png_image(maps, m, lm.scale));
    }
    out.meshes.push_back(lm);
  }
  write_baked_gltf(scene_path, scene.data(), out, output);
  stats.add_seconds("write", write_timer.seconds());
  stats.add_text("scene", scene_path);
  stats.add_text("traversal", std::string(traversal_name(traversal)));
  stats.add_text("output", output);
  stats.add("photons.global.emitted", static_cast<double>(shot.global.emitted), "photons",
            "photons emitted");
  stats.print(stderr);
  if (stats_path) stats.write_json(*stats_path);
  return 0;
}

}  // namespace caustic::app
