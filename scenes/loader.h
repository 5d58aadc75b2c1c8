// The glTF 2.0 loader: turns a .gltf or .glb file into world-space SceneData, following
// docs/scene-conventions.md (materials, lights, cameras, background) and validating every
// index, accessor and number it reads.
#pragma once

#include <stdexcept>
#include <string>

#include "core/scene_data.h"

namespace caustic {

/// A file that cannot be rendered. what() is one line: "<file>: <element>: <reason>", e.g.
/// "scenes/x.gltf: mesh 3 primitive 0: index 812 >= vertex count 640".
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Loads a .gltf or .glb (told apart by content, not by name).
///
/// - Geometry: every triangle primitive reachable from the default scene (model.scene, else
///   scene 0), transformed to world space; shading normals by the normal matrix; winding kept
///   counter-clockwise for mirroring transforms. Zero-area triangles are skipped.
/// - Materials: one per glTF material, in file order, then a "default" Lambertian 0.8 if some
///   primitive has no material.
/// - Cameras: every perspective camera node, depth first; named after the node, or
///   "camera N" (N = the glTF camera index) when the node has no name.
/// - Lights: KHR_lights_punctual lights placed by their nodes; zero-power lights are skipped.
///
/// Warnings go to stderr as "caustic: warning: <file>: <element>: <reason>", one line each,
/// once the file has loaded; a file that fails prints nothing and throws SceneError.
SceneData load_gltf(const std::string& path);

}  // namespace caustic
