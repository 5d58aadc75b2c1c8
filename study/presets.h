// Built-in studies (`caustic study --preset NAME`): the seed's experiments on shipped scenes,
// each a few minutes on 2 cores. docs/study.md describes what each shows.
#pragma once

#include <string>
#include <vector>

#include "study/study.h"

namespace caustic::study {

struct PresetInfo {
  std::string name, summary;
};

/// termination, samplers, gather-vs-shoot, light-vs-bsdf, photon-count, irradiance-cache,
/// progressive, progressive-furnace, radiosity, radiosity-caustics.
const std::vector<PresetInfo>& presets();

/// The preset's full configuration; `scenes_dir` is the folder of the shipped scenes.
/// Throws std::invalid_argument for an unknown name.
StudySpec preset(const std::string& name, const std::string& scenes_dir);

}  // namespace caustic::study
