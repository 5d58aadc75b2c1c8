// The farm flags of caustic render (docs/farm.md): --crop, --sample-range, --pass-range and
// --load-maps, parsed and checked before any work, and the header a partial render writes.
#pragma once

#include <memory>
#include <string>

#include "app/cli.h"
#include "core/partial.h"
#include "core/scene.h"
#include "passes/options.h"

namespace caustic::app {

/// "x0,y0,x1,y1" (pixels, x1 and y1 exclusive) into options.crop, "A:B" into the sample
/// range or (--pass-range, progressive pm) the pass range; usage errors name the flag. The crop is
/// checked against the frame later (check_crop), once the image size is known.
void parse_partial_flags(const cli::Args& args, RenderOptions& options);
/// Usage error unless the crop lies inside a width x height frame.
void check_crop(const RenderOptions& options, int width, int height);
/// --load-maps FILE: reads it (usage error naming the file for a bad one), checks that it was
/// shot from this scene with this render's seed, sampler and depth, and takes its photon
/// counts. Call before plan_maps; then check_loaded_maps once the maps a render uses are known.
void load_maps_flag(const cli::Args& args, const Scene& scene, RenderOptions& options);
void check_loaded_maps(const std::string& file, const RenderOptions& options);
/// The render's image-shaping flags, canonical ("--name=value" sorted, one per line-free
/// space), without the ones that do not change pixels (outputs, threads, quiet, the part's
/// own crop and range) and with --load-maps as the map file's checksum.
std::string image_flags_text(const cli::Args& args, const RenderOptions& options);
/// The header of this render's partial EXR.
PartialInfo partial_info(const cli::Args& args, const Scene& scene, const RenderOptions& options,
                         int width, int height, double splat_paths);

}  // namespace caustic::app
