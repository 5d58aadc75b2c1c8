// caustic bake: fill lightmaps from the global photon map (--solver photons) or a radiosity
// solution on their texels (--solver radiosity) and write a copy of the scene with them
// attached (TEXCOORD_1 + images), for real-time engines. See docs/lightmaps.md and
// docs/radiosity.md.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "app/common.h"
#include "core/image_io.h"
#include "core/version.h"
#include "lightmaps/lightmap.h"
#include "lightmaps/surface_texels.h"
#include "passes/lightmap.h"
#include "passes/radiosity.h"
#include "photon/shoot.h"
#include "scenes/bake_writer.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::UsageError;
namespace fs = std::filesystem;

namespace {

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

/// The lightmap coordinates of every triangle, and each mesh's file names (empty for a mesh
/// with no texels: all mirror or glass).
BakeOutput bake_output(const Lightmaps& maps, BakeMode mode) {
  BakeOutput out;
  out.mode = mode;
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
    BakedLightmap lm;
    if (atlas.meshes[m].width > 0) {
      const std::string stem = lightmap_file_stem(m, atlas.meshes[m].name);
      lm.png = stem + (mode == BakeMode::Unlit ? "-lit.png" : ".png");
      lm.exr = stem + ".exr";
    }
    out.meshes.push_back(lm);
  }
  return out;
}

/// Writes each mesh's EXR (irradiance, exact) and PNG (what engines read) into `dir`.
void write_lightmap_files(const Lightmaps& maps, const SceneData& scene, const fs::path& dir,
                          const Image::Metadata& meta, BakeOutput& out) {
  for (size_t m = 0; m < out.meshes.size(); ++m) {
    BakedLightmap& lm = out.meshes[m];
    if (lm.png.empty()) continue;
    Image exr = maps.image(m);
    exr.metadata = meta;
    exr.metadata.push_back({"caustic:mesh", maps.atlas().meshes[m].name});
    write_exr((dir / lm.exr).string(), exr);
    write_png((dir / lm.png).string(), out.mode == BakeMode::Unlit ? lit_texels(maps, scene, m)
                                                                   : png_image(maps, m, lm.scale));
  }
}

}  // namespace

std::vector<std::string_view> bake_flag_names() {
  return join({{"--output", "--solver", "--bake-mode", "--photons", "--max-depth", "--seed",
                "--sampler", "--threads", "--traversal", "--stats", "--quiet", "--verbose"},
               lightmap_flag_names(),
               bake_radiosity_flag_names()});
}

int cmd_bake(const std::vector<std::string>& argv) {
  const auto specs = command_flags("bake", bake_flag_names());
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(cli::format_help(
                   "caustic bake [SCENE] -o OUT.gltf [options]",
                   "Fills one lightmap per mesh of SCENE from the global photon map, or from a "
                   "radiosity\nsolution on the lightmap texels (--solver radiosity), and writes a "
                   "copy of the scene\nwith the lightmaps bound through its materials (TEXCOORD_1, "
                   "MOZ_lightmap or\nKHR_materials_unlit, PNG + EXR images).",
                   specs)
                   .c_str(),
               stdout);
    return 0;
  }
  const CommonOptions common = parse_common(args);
  const bool radiosity = parse_lightmap_solver(args) == LightmapSolver::Radiosity;
  reject_radiosity_flags(args, radiosity, "--solver radiosity");
  if (radiosity)
    for (const char* f : {"--photons", "--max-depth", "--sampler"})
      if (args.has(f)) throw UsageError(std::string(f) + " applies to --solver photons only");
  ShootOptions shoot;
  shoot.global_photons = count_flag(args, "--photons", kBakeDefaultPhotons, 0, kMaxPhotons);
  if (shoot.global_photons == 0) throw UsageError("--photons: bake needs at least 1 photon");
  shoot.max_depth = max_depth_flag(args);
  shoot.sampler = common.sampler;
  shoot.seed = common.seed;
  shoot.quiet = common.quiet;
  shoot.record_hits = true;
  const LightmapOptions lo =
      radiosity ? LightmapOptions()
                : parse_lightmap_options(args, default_render_lightmap().filter_radius);
  const RadiosityOptions ro = radiosity ? parse_radiosity_options(args) : RadiosityOptions();
  const BakeMode mode =
      parse_choice("--bake-mode", args.text("--bake-mode", "lightmap"), parse_bake_mode);
  const std::string output = args.text("--output", "baked.gltf");
  check_writable_destination("--output", output, ".gltf");
  auto stats_path = args.get("--stats");
  if (stats_path) check_writable_destination("--stats", *stats_path, ".json");

  Stats stats;
  LoadedScene loaded = load_scene(common);
  const Scene& scene = *loaded.scene;
  const std::string& scene_path = common.scene;
  stats.add_seconds("load", loaded.seconds);
  if (radiosity) require_diffuse_surface(scene, scene_path);
  if (scene.lights().empty())
    std::fprintf(stderr,
                 "caustic: warning: %s: the scene has no light of non-zero power; the lightmaps "
                 "will be black\n",
                 scene_path.c_str());
  ThreadLimit threads(common.threads);

  std::optional<Lightmaps> filled;
  uint64_t emitted = 0, stored = 0;
  if (radiosity) {
    filled = radiosity_lightmaps(scene, ro, stats, common.quiet).maps;
  } else {
    filled = prepare_lightmaps(scene.data(), lo, stats, shoot.quiet);  // texel areas first
    ShootResult shot = shoot_photons(scene, shoot);
    if (!shot.global.note.empty() && !common.quiet)
      std::fprintf(stderr, "caustic: note: %s\n", shot.global.note.c_str());
    stats.add_seconds("photons: global", shot.global.seconds);
    bake_lightmaps(*filled, shot.global, stats);
    emitted = shot.global.emitted;
    stored = shot.global.photons.size();
  }
  const Lightmaps& maps = *filled;

  Timer write_timer;
  BakeOutput out = bake_output(maps, mode);
  out.generator = version_string();
  Image::Metadata meta = output_metadata("bake", argv, common);
  meta.push_back({"caustic:method", "bake"});
  if (radiosity)
    meta.push_back({"caustic:lightmap-solver", "radiosity"});
  else
    meta.push_back({"caustic:photons", std::to_string(emitted) + " emitted"});
  write_lightmap_files(maps, scene.data(), fs::path(output).parent_path(), meta, out);
  const size_t lightmap_count =
      static_cast<size_t>(std::count_if(out.meshes.begin(), out.meshes.end(),
                                        [](const BakedLightmap& lm) { return !lm.png.empty(); }));
  write_baked_gltf(scene_path, scene.data(), out, output);
  stats.add_seconds("write", write_timer.seconds());
  stats.add_text("scene", scene_path);
  stats.add_text("traversal", std::string(traversal_name(common.traversal)));
  stats.add_text("output", output);
  stats.add_text("lightmaps.solver", radiosity ? "radiosity" : "photons", "lightmaps: solver");
  stats.add_text("bake_mode", bake_mode_name(mode));
  if (!radiosity)
    stats.add("photons.global.emitted", static_cast<double>(emitted), "photons", "photons emitted");
  char line[256];
  if (radiosity)
    std::snprintf(line, sizeof line, "bake (%s, radiosity), %zu lightmaps, %s texels, %.3g s",
                  bake_mode_name(mode), lightmap_count,
                  si_rate(static_cast<double>(maps.texels()), "").c_str(), stats.total_seconds());
  else
    std::snprintf(
        line, sizeof line, "bake (%s), %s photons stored, %zu lightmaps, %s texels, %.3g s",
        bake_mode_name(mode), si_rate(static_cast<double>(stored), "").c_str(), lightmap_count,
        si_rate(static_cast<double>(maps.texels()), "").c_str(), stats.total_seconds());
  report(common, stats, {line, "wrote " + output + " and its lightmaps beside it"});
  if (stats_path) stats.write_json(*stats_path);
  return 0;
}

}  // namespace caustic::app
