// Vertex connection and merging (Georgiev, Krivanek, Davidovic and Slusallek 2012). Iteration
// i (one sample per pixel) first traces one light path per pixel (sample i of that pixel's
// sequence, with bdpt's dimensions), keeps their non-specular vertices and indexes them in a
// hash grid of radius r_i (passes/vertex_grid.h); then each pixel's camera path (sample i
// too) joins its own light path by bdpt's connections and every light path of the iteration
// by merging (a density estimate over the disc of radius r_i), all weighted together by the
// power heuristic (passes/bidir.h). The radius shrinks by photon/progressive.h's schedule
// (r_i^2 = r_1^2 progressive_radius2_scale(i, alpha)), so merging's bias vanishes as the
// iterations grow: the estimate is consistent. --vcm-mode bpt is bdpt's estimator (no grid),
// ppm merges at the first non-specular camera vertex only (no MIS), bpm merges at every one.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "passes/bidir.h"
#include "passes/estimators.h"
#include "passes/vertex_grid.h"

namespace caustic {

namespace {

constexpr int kTile = 16;  // the driver's tiles: splats come in the same order as bdpt's

BidirSetup vcm_setup(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& o) {
  BidirSetup b{scene, camera, o.max_depth, o.rr_depth};
  const VcmMode m = o.vcm.mode;
  b.connect = m == VcmMode::Vcm || m == VcmMode::Bpt;
  b.merge = m != VcmMode::Bpt;
  b.merge_first = m == VcmMode::Ppm;
  b.set_neighbours();
  return b;
}

class Vcm final : public BidirectionalPass {
 public:
  Vcm(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& o)
      : setup_(vcm_setup(scene, camera, o)),
        options_(o),
        radius1_(o.vcm.radius > 0 ? o.vcm.radius
                                  : kVcmRadiusFraction * length(scene.bounds().extent())),
        proto_(make_sampler(o.sampler, o.seed, std::max<uint32_t>(o.spp, 1))),
        samplers_([this] { return proto_->clone(); }) {
    if (!(radius1_ > 0) || !std::isfinite(radius1_)) radius1_ = 1e-3f;
    for (int y = 0; y < camera.height(); y += kTile)
      for (int x = 0; x < camera.width(); x += kTile)
        tiles_.push_back(
            {x, y, std::min(x + kTile, camera.width()), std::min(y + kTile, camera.height())});
  }

  uint32_t max_round() const override { return 1; }

  std::vector<std::vector<Splat>> prepare(uint64_t first, uint32_t, RayCounts& rays) override {
    const PerspectiveCamera& camera = setup_.camera;
    const double light_paths = static_cast<double>(camera.width()) * camera.height();
    const float r = radius1_ * static_cast<float>(
                                   std::sqrt(progressive_radius2_scale(first + 1, options_.alpha)));
    setup_.set_merging(r, light_paths);
    last_radius_ = r;
    std::vector<std::vector<Splat>> splats(tiles_.size());
    std::vector<std::vector<LightVertex>> vertices(tiles_.size());
    std::vector<std::vector<uint32_t>> counts(tiles_.size());
    tbb::enumerable_thread_specific<RayCounts> tile_rays;
    tbb::parallel_for(size_t(0), tiles_.size(), [&](size_t ti) {
      Sampler& sampler = *samplers_.local();
      const Tile& t = tiles_[ti];
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x) {
          sampler.start(static_cast<uint32_t>(x), static_cast<uint32_t>(y), first);
          const size_t before = vertices[ti].size();
          trace_light_path(setup_, sampler, vertices[ti], splats[ti], tile_rays.local());
          counts[ti].push_back(static_cast<uint32_t>(vertices[ti].size() - before));
        }
    });
    for (const RayCounts& c : tile_rays) rays += c;
    gather(vertices, counts);
    if (setup_.merge) grid_.build(vertices_, r);
    setup_.grid = setup_.merge ? &grid_ : nullptr;
    vertices_total_ += static_cast<double>(vertices_.size());
    ++iterations_;
    return splats;
  }

  Color li(Sampler& sampler, SampleId id, Vec2 raster, RayCounts& rays, std::vector<Splat>&,
           StrategySink* sink) const override {
    const uint32_t pixel = id.y * static_cast<uint32_t>(setup_.camera.width()) + id.x;
    const std::span<const LightVertex> path(vertices_.data() + starts_[pixel],
                                            starts_[pixel + 1] - starts_[pixel]);
    return trace_camera_path(setup_, setup_.camera.generate(raster), sampler, path, pixel, rays,
                             sink);
  }

  void add_stats(Stats& st, uint64_t) const override {
    st.add_text("vcm_mode", std::string(vcm_mode_name(options_.vcm.mode)), "vcm mode");
    st.add("vcm_alpha", options_.alpha, "", "radius schedule alpha");
    st.add("vcm_radius_first", radius1_, "m", "merging radius, first iteration");
    st.add("vcm_radius_last", last_radius_, "m", "merging radius, last iteration");
    st.add("vcm_iterations", static_cast<double>(iterations_), "iterations", "iterations");
    st.add("light_vertices_per_iteration", iterations_ ? vertices_total_ / iterations_ : 0.0,
           "vertices", "light vertices per iteration");
  }

 private:
  struct Tile {
    int x0, y0, x1, y1;
  };

  /// The tiles' vertices as one array in pixel order, with each pixel's range: pixel p's light
  /// path is vertices_[starts_[p], starts_[p + 1]).
  void gather(const std::vector<std::vector<LightVertex>>& vertices,
              const std::vector<std::vector<uint32_t>>& counts) {
    const int w = setup_.camera.width();
    const size_t pixels = static_cast<size_t>(w) * setup_.camera.height();
    struct Where {
      size_t tile = 0, begin = 0, count = 0;
    };
    std::vector<Where> where(pixels);
    for (size_t ti = 0; ti < tiles_.size(); ++ti) {
      const Tile& t = tiles_[ti];
      size_t k = 0, pos = 0;
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x, ++k) {
          where[static_cast<size_t>(y) * w + x] = {ti, pos, counts[ti][k]};
          pos += counts[ti][k];
        }
    }
    vertices_.clear();
    starts_.assign(pixels + 1, 0);
    for (size_t p = 0; p < pixels; ++p) {
      starts_[p] = static_cast<uint32_t>(vertices_.size());
      const auto& from = vertices[where[p].tile];
      vertices_.insert(vertices_.end(), from.begin() + where[p].begin,
                       from.begin() + where[p].begin + where[p].count);
    }
    starts_[pixels] = static_cast<uint32_t>(vertices_.size());
  }

  BidirSetup setup_;
  const RenderOptions& options_;
  float radius1_, last_radius_ = 0;
  std::unique_ptr<Sampler> proto_;
  tbb::enumerable_thread_specific<std::unique_ptr<Sampler>> samplers_;
  std::vector<Tile> tiles_;
  std::vector<LightVertex> vertices_;
  std::vector<uint32_t> starts_;
  LightVertexGrid grid_;
  uint64_t iterations_ = 0;
  double vertices_total_ = 0;
};

}  // namespace

std::unique_ptr<BidirectionalPass> make_vcm(const Scene& scene, const PerspectiveCamera& camera,
                                            const RenderOptions& options) {
  return std::make_unique<Vcm>(scene, camera, options);
}

}  // namespace caustic
