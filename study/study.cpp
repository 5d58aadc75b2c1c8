#include "study/study.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "core/image_io.h"
#include "core/progress.h"
#include "core/stats.h"
#include "scenes/loader.h"

namespace caustic::study {

namespace {

using std::invalid_argument;

Rgb film_rgb(const Film& film) {
  Rgb out{film.width(), film.height(), {}};
  out.v.reserve(out.pixels() * 3);
  for (int y = 0; y < film.height(); ++y)
    for (int x = 0; x < film.width(); ++x) {
      Color c = film.value(x, y);
      for (int k = 0; k < 3; ++k) out.v.push_back(c[k]);
    }
  return out;
}

std::vector<double> film_variance(const Film& film) {
  std::vector<double> out;
  out.reserve(static_cast<size_t>(film.width()) * film.height() * 3);
  for (int y = 0; y < film.height(); ++y)
    for (int x = 0; x < film.width(); ++x) {
      Color c = film.variance_of_mean(x, y);
      for (int k = 0; k < 3; ++k) out.push_back(c[k]);
    }
  return out;
}

int channel_index(const Image& img, const std::string& name) {
  for (size_t i = 0; i < img.channels.size(); ++i)
    if (img.channels[i] == name) return static_cast<int>(i);
  return -1;
}

Reference reference_from_file(const std::string& path, int width, int height) {
  Image img;
  try {
    img = read_image(path);
  } catch (const std::runtime_error& e) {
    throw invalid_argument(std::string("reference: ") + e.what());
  }
  // Radiance needs floating point: an 8- or 16-bit image (PNG, JPEG) is display-referred and
  // clipped.
  if (!img.floating_point)
    throw invalid_argument(path +
                           ": the reference must be an OpenEXR image or another floating-point "
                           "format OpenImageIO reads (TIFF, HDR, ...): it holds radiance, W m^-2 "
                           "sr^-1; an 8- or 16-bit image is display-referred");
  if (img.width != width || img.height != height)
    throw invalid_argument(path + ": the reference is " + std::to_string(img.width) + "x" +
                           std::to_string(img.height) + " pixels, the study renders " +
                           std::to_string(width) + "x" + std::to_string(height));
  int rgb[3] = {channel_index(img, "R"), channel_index(img, "G"), channel_index(img, "B")};
  int var[3] = {channel_index(img, "variance.R"), channel_index(img, "variance.G"),
                channel_index(img, "variance.B")};
  if (rgb[0] < 0 || rgb[1] < 0 || rgb[2] < 0)
    throw invalid_argument(path + ": the reference has no R, G, B channels");
  const bool noise = var[0] >= 0 && var[1] >= 0 && var[2] >= 0;
  Reference ref{{width, height, {}}, {}, noise};
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) {
        ref.image.v.push_back(img.at(x, y, rgb[c]));
        ref.variance.push_back(noise ? img.at(x, y, var[c]) : 0.0);
      }
  return ref;
}

std::vector<PassTime> pass_times(const Stats& stats) {
  std::vector<PassTime> out;
  const nlohmann::json j = stats.to_json();
  if (!j.contains("pass_seconds")) return out;
  for (const auto& [name, value] : j["pass_seconds"].items())
    out.push_back({name, value.get<double>()});
  return out;
}

double largest(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

std::string fixed(double x, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << x;
  return s.str();
}

}  // namespace

namespace {

void check_budgets(const std::vector<double>& budgets, BudgetKind kind) {
  if (budgets.empty()) throw invalid_argument("no budgets");
  for (double b : budgets) {
    if (!(b > 0) || !std::isfinite(b)) throw invalid_argument("budgets must be positive");
    if (kind == BudgetKind::Samples && (b != std::floor(b) || b > 1e7))
      throw invalid_argument("sample budgets must be whole numbers in [1, 10000000]");
  }
  for (size_t i = 0; i < budgets.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (budgets[i] == budgets[j])
        throw invalid_argument("budget " + fixed(budgets[i], 6) + " is listed twice");
}

/// Both sides in 0..16384, and at least one of them given (the other from the aspect ratio).
bool image_size_ok(int width, int height) {
  const auto side_ok = [](int v) { return v >= 0 && v <= 16384; };
  return side_ok(width) && side_ok(height) && (width || height);
}

void check_reference(const ReferenceSpec& r, BudgetKind kind) {
  if (r.kind == ReferenceSpec::Kind::Analytic && !(std::isfinite(r.value) && r.value >= 0))
    throw invalid_argument("the analytic value must be a finite radiance >= 0");
  if (r.kind != ReferenceSpec::Kind::Render) return;
  if (!(r.amount >= 0) || !std::isfinite(r.amount)) throw invalid_argument("bad reference budget");
  if (kind == BudgetKind::Samples && r.amount != std::floor(r.amount))
    throw invalid_argument("the reference's sample count must be a whole number");
}

}  // namespace

void StudySpec::validate() const {
  if (variants.empty()) throw invalid_argument("no methods to study");
  check_budgets(budgets, budget_kind);
  if (repeats < 2 || repeats > 10000)
    throw invalid_argument("repeats must lie in [2, 10000] (variance needs two)");
  if (!image_size_ok(width, height)) throw invalid_argument("image size out of range");
  check_reference(reference, budget_kind);
}

void mark_pareto(std::vector<Row>& rows) {
  for (Row& r : rows) {
    r.pareto = true;
    for (const Row& o : rows)
      if (&o != &r && o.seconds <= r.seconds && o.err.mse <= r.err.mse &&
          (o.seconds < r.seconds || o.err.mse < r.err.mse)) {
        r.pareto = false;
        break;
      }
  }
}

namespace {

/// The spec's camera: the one of that name (the last, should two share it), else the first.
Camera study_camera(const SceneData& data, const StudySpec& spec) {
  if (spec.camera.empty()) return data.cameras.front();
  const Camera* cam = nullptr;
  for (const Camera& c : data.cameras)
    if (c.name == spec.camera) cam = &c;
  if (!cam) throw invalid_argument("no camera named '" + spec.camera + "' in " + spec.scene);
  return *cam;
}

struct ImageSize {
  int width, height;
};

/// The spec's image size, a side it leaves at 0 from the other and the camera's aspect ratio.
ImageSize study_size(const StudySpec& spec, const Camera& camera) {
  const double aspect = camera.aspect > 0 ? camera.aspect : 1.0;
  int width = spec.width, height = spec.height;
  if (!height) height = std::max(1, static_cast<int>(std::lround(width / aspect)));
  if (!width) width = std::max(1, static_cast<int>(std::lround(height * aspect)));
  return {width, height};
}

bool renders_reference(const StudySpec& spec) {
  return spec.reference.kind == ReferenceSpec::Kind::Render;
}

/// The rendered reference's budget: the spec's, else 20 x the largest budget.
double reference_amount(const StudySpec& spec) {
  return spec.reference.amount > 0 ? spec.reference.amount : 20 * largest(spec.budgets);
}

/// The study's progress bar, labelled "study done/renders", in budget units (seconds, or
/// samples per pixel as a proxy for time).
class StudyProgress {
 public:
  explicit StudyProgress(const StudySpec& spec)
      : renders_(spec.budgets.size() * spec.variants.size() * spec.repeats +
                 (renders_reference(spec) ? 1 : 0)),
        progress_("study", units(spec), spec.quiet) {
    progress_.set_label(label());
  }
  void render_done(double units) {
    ++done_;
    progress_.set_label(label());
    progress_.add(units);
  }
  void finish() { progress_.finish(); }

 private:
  static double units(const StudySpec& spec) {
    double units = renders_reference(spec) ? reference_amount(spec) : 0;
    for (double b : spec.budgets)
      units += b * spec.repeats * static_cast<double>(spec.variants.size());
    return units;
  }
  std::string label() const {
    return "study " + std::to_string(done_) + "/" + std::to_string(renders_);
  }
  size_t done_ = 0;
  const size_t renders_;
  Progress progress_;
};

struct StudyReference {
  Reference ref;
  ReferenceInfo info;
};

StudyReference analytic_reference(const ReferenceSpec& spec, int width, int height) {
  StudyReference r;
  r.ref.image = {width, height,
                 std::vector<double>(static_cast<size_t>(width) * height * 3, spec.value)};
  r.ref.variance.assign(r.ref.image.v.size(), 0.0);
  r.info.kind = "analytic";
  r.info.description =
      "analytic: " + fixed(spec.value, 6) + " W m^-2 sr^-1 in every pixel (no noise)";
  return r;
}

StudyReference file_reference(Reference ref, const std::string& file) {
  StudyReference r{std::move(ref), {}};
  r.info.kind = "file";
  r.info.noise_known = r.ref.noise_known;
  r.info.description = file + (r.ref.noise_known ? " (noise from its variance layer)"
                                                 : " (no variance layer: its own noise is "
                                                   "unknown and counts as error)");
  return r;
}

/// path, MIS, Russian roulette. The independent sampler, so that the film's variance of the
/// mean (sample variance / n) is an honest estimate of the reference's own noise (for a
/// low-discrepancy sampler it overstates it).
StudyReference rendered_reference(const Scene& scene, const PerspectiveCamera& camera,
                                  const StudySpec& spec) {
  RenderOptions o;
  o.method = Method::Path;
  o.sampler = SamplerKind::Independent;
  o.seed = spec.seed + kReferenceSeedOffset;
  o.max_depth = spec.reference.max_depth;
  o.quiet = true;
  if (spec.budget_kind == BudgetKind::Seconds)
    o.time_budget = reference_amount(spec);
  else
    o.spp = static_cast<uint32_t>(reference_amount(spec));
  Timer t;
  RenderResult rendered = render(scene, camera, o);
  StudyReference r;
  r.info.seconds = t.seconds();
  r.info.spp = static_cast<double>(rendered.samples_per_pixel);
  r.ref.image = film_rgb(rendered.film);
  r.ref.variance = film_variance(rendered.film);
  r.info.kind = "render";
  r.info.description = "path (MIS, Russian roulette, independent sampler), " +
                       fixed(r.info.spp, 8) + " spp in " + fixed(r.info.seconds, 4) + " s, seed " +
                       std::to_string(o.seed);
  return r;
}

/// The reference's own noise (the mean variance of its pixels) and its mean.
void add_noise_and_mean(StudyReference& r) {
  const std::vector<double>& variance = r.ref.variance;
  for (size_t i = 0; i < variance.size(); ++i) {
    r.info.noise += variance[i] / static_cast<double>(variance.size());
    r.info.mean += r.ref.image.v[i] / static_cast<double>(variance.size());
  }
}

/// One render of a variant: its wall time (the scene analysis and the whole render() call:
/// shooting, caches, image pass), samples per pixel, pass times and image.
struct Repeat {
  double seconds = 0, spp = 0;
  std::vector<PassTime> passes;
  Rgb image;
};

/// Repeat r of a variant at a budget: seed + r, no layers.
RenderOptions repeat_options(const Variant& variant, const StudySpec& spec, int r, double budget) {
  RenderOptions o = variant.options;
  o.seed = spec.seed + static_cast<uint64_t>(r);
  o.quiet = true;
  o.layers = FilmLayers{};
  if (spec.budget_kind == BudgetKind::Seconds)
    o.time_budget = budget;
  else
    o.spp = static_cast<uint32_t>(budget), o.time_budget = 0;
  return o;
}

Repeat render_repeat(const Scene& scene, const PerspectiveCamera& camera, const MapModes& maps,
                     RenderOptions o) {
  Timer t;
  // As `caustic render` does: the scene analysis decides the maps (auto|on|off), and its
  // time counts as part of the render's.
  Stats plan;
  plan_maps(scene, camera, o, maps, plan);
  RenderResult rr = render(scene, camera, o);
  const double seconds = t.seconds();
  rr.stats.merge(plan);
  return {seconds, static_cast<double>(rr.samples_per_pixel), pass_times(rr.stats),
          film_rgb(rr.film)};
}

/// Adds one repeat's pass times to the means over n repeats (passes in order of first
/// appearance).
void add_pass_means(std::vector<PassTime>& means, const std::vector<PassTime>& passes, int n) {
  for (const PassTime& p : passes) {
    auto it = std::find_if(means.begin(), means.end(),
                           [&](const PassTime& q) { return q.name == p.name; });
    if (it == means.end())
      means.push_back({p.name, p.seconds / n});
    else
      it->seconds += p.seconds / n;
  }
}

/// A variant's row at one budget: means over its repeats, and their error against the
/// reference.
Row measured_row(const Variant& variant, double budget, std::vector<Repeat> repeats,
                 const Reference& ref) {
  Row row;
  row.variant = variant.label;
  row.method = std::string(method_name(variant.options.method));
  row.param = variant.param;
  row.value = variant.value;
  row.budget = budget;
  const int n = static_cast<int>(repeats.size());
  std::vector<Rgb> images;
  row.seconds_min = INFINITY;
  for (Repeat& r : repeats) {
    row.seconds += r.seconds / n;
    row.seconds_min = std::min(row.seconds_min, r.seconds);
    row.seconds_max = std::max(row.seconds_max, r.seconds);
    row.spp += r.spp / n;
    add_pass_means(row.passes, r.passes, n);
    images.push_back(std::move(r.image));
  }
  row.err = error_figures(images, ref);
  row.efficiency = row.err.mse > 0 ? 1.0 / (row.err.mse * row.seconds) : 0.0;
  row.error_map = per_pixel_mse(images, ref);
  row.first_image = std::move(images.front());
  return row;
}

}  // namespace

StudyResult run_study(const StudySpec& spec) {
  spec.validate();
  Timer total;
  SceneData data = load_gltf(spec.scene);
  const Camera camera_data = study_camera(data, spec);
  const ImageSize size = study_size(spec, camera_data);
  Scene scene(std::move(data), spec.traversal);
  PerspectiveCamera camera(camera_data, size.width, size.height);

  StudyResult result;
  result.spec = spec;
  result.width = size.width;
  result.height = size.height;
  // A reference file is read before any render, so that a bad one fails at once.
  std::optional<Reference> file_ref;
  if (spec.reference.kind == ReferenceSpec::Kind::File)
    file_ref = reference_from_file(spec.reference.file, size.width, size.height);
  StudyProgress progress(spec);
  StudyReference ref;
  if (spec.reference.kind == ReferenceSpec::Kind::Analytic) {
    ref = analytic_reference(spec.reference, size.width, size.height);
  } else if (spec.reference.kind == ReferenceSpec::Kind::File) {
    ref = file_reference(std::move(*file_ref), spec.reference.file);
  } else {
    ref = rendered_reference(scene, camera, spec);
    progress.render_done(reference_amount(spec));
  }
  add_noise_and_mean(ref);
  result.reference_image = ref.ref.image;
  result.reference_info = ref.info;

  for (const Variant& variant : spec.variants)
    for (double budget : spec.budgets) {
      std::vector<Repeat> repeats;
      for (int r = 0; r < spec.repeats; ++r) {
        repeats.push_back(
            render_repeat(scene, camera, variant.maps, repeat_options(variant, spec, r, budget)));
        progress.render_done(budget);
      }
      result.rows.push_back(measured_row(variant, budget, std::move(repeats), ref.ref));
    }
  progress.finish();
  mark_pareto(result.rows);
  result.total_seconds = total.seconds();
  return result;
}

}  // namespace caustic::study
