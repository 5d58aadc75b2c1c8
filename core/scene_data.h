// The scene as loaded from a file: plain data in world space, before any acceleration
// structure is built. scenes/loader produces it; core/scene turns it into a renderable Scene.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/material.h"
#include "core/math.h"
#include "core/texture.h"

namespace caustic {

struct Camera {
  std::string name;  // the glTF node's name
  Vec3 position;
  Vec3 right, up, forward;  // world-space unit vectors: +X, +Y and -Z of the node
  float yfov = 0.8f;        // vertical field of view, radians
  float aspect = 0;         // glTF aspectRatio; 0 when the file gives none
  int gltf_camera = -1;     // index into the file's cameras (-1: built in code)
};

enum class PunctualKind : uint8_t { Point, Spot, Directional };

struct PunctualLight {
  std::string name;
  PunctualKind kind = PunctualKind::Point;
  Vec3 position;
  Vec3 direction{0, 0, -1};  // direction the light travels (node's -Z), spot/directional
  Color intensity;           // point/spot: W sr^-1; directional: irradiance W m^-2
  float inner_cone = 0;      // spot: radians
  float outer_cone = kPi / 4;
  int gltf_light = -1;  // index into the file's KHR_lights_punctual lights (-1: built in code)
};

struct Triangle {
  std::array<uint32_t, 3> v;  // indices into positions (and normals / uvs)
  uint32_t material = 0;
  bool has_normals = false;
  bool has_uvs = false;
  bool has_uv1 = false;     // TEXCOORD_1 (lightmap atlas coordinates) in uv1s
  uint32_t mesh = 0;        // index into SceneData::meshes (0 when the scene has none)
  bool has_colors = false;  // COLOR_0 in colors (multiplies the base colour)
};

/// One placed mesh: a glTF node's mesh, transformed to world space (a mesh referenced by two
/// nodes is two instances). Lightmaps have one atlas per instance.
struct MeshInstance {
  std::string name;    // the node's name, else the mesh's, else "mesh N"
  int node = -1;       // glTF node index (-1 for scenes built in code)
  int gltf_mesh = -1;  // glTF mesh index
};

struct SceneData {
  std::string source;  // file name, for messages
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  // same size as positions (unused entries zero)
  std::vector<Vec2> uvs;      // same size as positions (unused entries zero)
  std::vector<Vec2> uv1s;  // TEXCOORD_1; same size as positions, or empty when no primitive has it
  std::vector<Color> colors;  // COLOR_0 (linear RGB); same size as positions, or empty
  std::vector<Triangle> triangles;
  std::vector<MeshInstance>
      meshes;  // by Triangle::mesh; may be empty (then all triangles are mesh 0)
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<PunctualLight> lights;
  std::vector<Camera> cameras;  // depth-first order from the default scene's nodes
  Color background{0, 0, 0};
  /// World coordinates of the render-space origin: every position above is relative to it
  /// (the loader moves scenes far from the world origin next to it; docs/scene-conventions.md).
  Vec3d origin;
};

/// The largest |coordinate| the loader accepts in render space, in metres: far below Embree's
/// range (about 1.8e18), with room for squared distances in float.
inline constexpr double kMaxCoordinate = 1e15;

}  // namespace caustic
