#include "photon/dump.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>

#include "core/rng.h"
#include "core/stats.h"

namespace caustic {

namespace {

Image rgb_image(int w, int h) {
  Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B"};
  img.pixels.assign(static_cast<size_t>(w) * h * 3, 0.0f);
  return img;
}

void put(Image& img, int x, int y, Color c) {
  float* p = &img.pixels[(static_cast<size_t>(y) * img.width + x) * 3];
  p[0] = c.x;
  p[1] = c.y;
  p[2] = c.z;
}

/// The first non-delta hit along a camera ray through ideal specular chains.
struct DiffuseHit {
  SurfaceHit hit;
  Vec3 wo;
  Color throughput;
};

std::optional<DiffuseHit> first_diffuse_hit(const Scene& scene, Ray ray, Pcg32& rng,
                                            int max_depth) {
  Color beta(1.0f);
  for (int depth = 0; depth <= max_depth; ++depth) {
    auto hit = scene.intersect(ray);
    if (!hit) return std::nullopt;
    Vec3 wo = -ray.d;
    Bsdf b = scene.bsdf(*hit);
    if (!b.is_delta()) return DiffuseHit{*hit, wo, beta};
    Vec3 ns = hit->ns, ng = hit->ng;
    if (!b.has_transmission() && dot(wo, ng) < 0) {
      ns = -ns;
      ng = -ng;
    }
    Frame f(ns);
    auto s = b.sample(f.to_local(wo), rng.next_float(), rng.next_2d(), Transport::Radiance);
    if (!s) return std::nullopt;
    beta *= s->weight;
    if (is_black(beta)) return std::nullopt;
    ray = Scene::spawn(*hit, f.to_world(s->wi));
  }
  return std::nullopt;
}

}  // namespace

Image view_radiance(const Scene& scene, const PerspectiveCamera& camera, const PhotonMap& map,
                    const ViewOptions& options) {
  Image img = rgb_image(camera.width(), camera.height());
  tbb::parallel_for(0, camera.height(), [&](int y) {
    PhotonQuery query;
    for (int x = 0; x < camera.width(); ++x) {
      Pcg32 rng(hash_combine(options.seed, static_cast<uint64_t>(y) * camera.width() + x));
      Color sum;
      for (int s = 0; s < options.spp; ++s) {
        Ray ray = camera.generate({x + rng.next_float(), y + rng.next_float()});
        auto d = first_diffuse_hit(scene, ray, rng, options.max_specular_depth);
        if (!d) continue;
        Bsdf b = scene.bsdf(d->hit);
        Vec3 n = dot(d->wo, d->hit.ng) < 0 ? -d->hit.ng : d->hit.ng;
        Vec3 ns = dot(d->hit.ns, n) < 0 ? -d->hit.ns : d->hit.ns;
        Color l = radiance_estimate(map, query, d->hit.p, n, d->wo, b, Frame(ns), options.estimate);
        sum += d->throughput * l;
      }
      put(img, x, y, sum / static_cast<float>(std::max(options.spp, 1)));
    }
  });
  return img;
}

Image view_photon_splats(const Scene& scene, const PerspectiveCamera& camera,
                         const PhotonMap& map) {
  Image img = rgb_image(camera.width(), camera.height());
  const auto photons = map.photons();
  // Splats are summed per pixel in photon order (serially), so the result is deterministic.
  std::vector<int32_t> pixel_of(photons.size(), -1);
  tbb::parallel_for(size_t(0), photons.size(), [&](size_t i) {
    const Photon& p = photons[i];
    auto c = camera.connect(p.position);
    if (!c) return;
    // Visible when nothing blocks the segment short of the photon's surface.
    Ray r{camera.position(), -c->wi, c->dist * (1 - 1e-3f)};
    if (scene.occluded(r)) return;
    pixel_of[i] = static_cast<int>(c->raster.y) * camera.width() + static_cast<int>(c->raster.x);
  });
  for (size_t i = 0; i < photons.size(); ++i) {
    if (pixel_of[i] < 0) continue;
    float* px = &img.pixels[static_cast<size_t>(pixel_of[i]) * 3];
    px[0] += photons[i].power.x;
    px[1] += photons[i].power.y;
    px[2] += photons[i].power.z;
  }
  return img;
}

Image view_shadow(const Scene& scene, const PerspectiveCamera& camera, const PhotonMap& shadow,
                  const EstimateOptions& options) {
  Image img = rgb_image(camera.width(), camera.height());
  tbb::parallel_for(0, camera.height(), [&](int y) {
    PhotonQuery query;
    for (int x = 0; x < camera.width(); ++x) {
      auto hit = scene.intersect(camera.generate({x + 0.5f, y + 0.5f}));
      if (!hit) continue;
      auto near = query.knn(shadow, hit->p, options.k, options.max_radius);
      if (near.empty()) continue;
      float lit = 0, shadowed = 0;
      for (const Neighbor& nb : near) {
        uint8_t f = shadow[nb.index].flags;
        if (f & photon_flags::kShadow) shadowed += 1;
        if (f & photon_flags::kLit) lit += 1;
      }
      float n = static_cast<float>(near.size());
      put(img, x, y, {shadowed / n, lit / n, 0});
    }
  });
  return img;
}

Image normalized_for_display(const Image& image) {
  std::vector<float> values;
  for (size_t i = 0; i < image.pixels.size(); i += image.channels.size())
    for (int c = 0; c < 3; ++c)
      if (image.pixels[i + c] > 0) values.push_back(image.pixels[i + c]);
  Image out = image;
  if (values.empty()) return out;
  size_t k = static_cast<size_t>(0.99 * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  float scale = values[k] > 0 ? 1.0f / values[k] : 1.0f;
  for (size_t i = 0; i < out.pixels.size(); i += out.channels.size())
    for (int c = 0; c < 3; ++c) out.pixels[i + c] *= scale;
  return out;
}

void write_ply(const std::string& path, const PhotonMap& map) {
  const auto photons = map.photons();
  std::vector<float> brightest;
  brightest.reserve(photons.size());
  for (const Photon& p : photons) brightest.push_back(max_component(p.power));
  float scale = 1;
  if (!brightest.empty()) {
    size_t k = static_cast<size_t>(0.99 * (brightest.size() - 1));
    std::nth_element(brightest.begin(), brightest.begin() + k, brightest.end());
    if (brightest[k] > 0) scale = 1.0f / brightest[k];
  }
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment caustic photon map: power as colour\nelement "
      "vertex " +
      std::to_string(photons.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar "
      "green\nproperty uchar blue\nend_header\n";
  size_t header = out.size();
  out.resize(header + photons.size() * 15);
  char* w = out.data() + header;
  for (const Photon& p : photons) {
    float xyz[3] = {p.position.x, p.position.y, p.position.z};
    std::memcpy(w, xyz, 12);
    for (int c = 0; c < 3; ++c)
      w[12 + c] = static_cast<char>(
          static_cast<uint8_t>(std::lround(clamp(p.power[c] * scale, 0.0f, 1.0f) * 255)));
    w += 15;
  }
  write_text_atomic(path, out);
}

}  // namespace caustic
