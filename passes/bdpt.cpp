// Bidirectional path tracing (Veach and Guibas 1995; Veach 1997, chapter 10): for every camera
// sample, a light subpath and a camera subpath, joined by every (s, t) strategy of
// passes/bidir.h (the camera path finding emission, next-event estimation, connections of
// every camera vertex to every light vertex, light vertices connected to the camera), each
// weighted by the power heuristic over all strategies of its path length. The light subpath
// is traced first, with the sample's own numbers (docs/sampling.md), so the image depends on
// nothing but (seed, pixel, sample index).
#include <tbb/enumerable_thread_specific.h>

#include "passes/bidir.h"
#include "passes/estimators.h"

namespace caustic {

namespace {

class Bdpt final : public BidirectionalPass {
 public:
  Bdpt(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& o)
      : setup_{scene, camera, o.max_depth, o.rr_depth} {
    setup_.set_neighbours();
  }

  uint32_t max_round() const override { return UINT32_MAX; }
  std::vector<std::vector<Splat>> prepare(uint64_t, uint32_t, RayCounts&) override { return {}; }

  Color li(Sampler& sampler, SampleId id, Vec2 raster, RayCounts& rays, std::vector<Splat>& splats,
           StrategySink* sink) const override {
    const uint32_t pixel = id.y * static_cast<uint32_t>(setup_.camera.width()) + id.x;
    return bdpt_sample(setup_, sampler, raster, pixel, scratch_.local(), splats, rays, sink);
  }

  void add_stats(Stats&, uint64_t) const override {}

 private:
  BidirSetup setup_;
  mutable tbb::enumerable_thread_specific<std::vector<LightVertex>> scratch_;
};

}  // namespace

std::unique_ptr<BidirectionalPass> make_bdpt(const Scene& scene, const PerspectiveCamera& camera,
                                             const RenderOptions& options) {
  return std::make_unique<Bdpt>(scene, camera, options);
}

}  // namespace caustic
