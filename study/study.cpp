#include "study/study.h"

#include <algorithm>
#include <cmath>
#include <fstream>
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

/// True when the file starts with OpenEXR's magic number.
bool is_exr_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  unsigned char magic[4] = {};
  f.read(reinterpret_cast<char*>(magic), 4);
  return f.gcount() == 4 && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 &&
         magic[3] == 0x01;
}

Reference reference_from_file(const std::string& path, int width, int height) {
  // Radiance needs floating point: an 8-bit image (PNG, JPEG) is display-referred and clipped.
  if (!is_exr_file(path))
    throw invalid_argument(path +
                           ": the reference must be an OpenEXR image (it holds radiance, "
                           "W m^-2 sr^-1; an 8-bit image is display-referred)");
  Image img;
  try {
    img = read_image(path);
  } catch (const std::runtime_error& e) {
    throw invalid_argument(std::string("reference: ") + e.what());
  }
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

void StudySpec::validate() const {
  if (variants.empty()) throw invalid_argument("no methods to study");
  if (budgets.empty()) throw invalid_argument("no budgets");
  for (double b : budgets) {
    if (!(b > 0) || !std::isfinite(b)) throw invalid_argument("budgets must be positive");
    if (budget_kind == BudgetKind::Samples && (b != std::floor(b) || b > 1e7))
      throw invalid_argument("sample budgets must be whole numbers in [1, 10000000]");
  }
  for (size_t i = 0; i < budgets.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (budgets[i] == budgets[j])
        throw invalid_argument("budget " + fixed(budgets[i], 6) + " is listed twice");
  if (repeats < 2 || repeats > 10000)
    throw invalid_argument("repeats must lie in [2, 10000] (variance needs two)");
  if (width < 0 || width > 16384 || height < 0 || height > 16384 || (!width && !height))
    throw invalid_argument("image size out of range");
  if (reference.kind == ReferenceSpec::Kind::Analytic &&
      !(std::isfinite(reference.value) && reference.value >= 0))
    throw invalid_argument("the analytic value must be a finite radiance >= 0");
  if (reference.kind == ReferenceSpec::Kind::Render) {
    if (!(reference.amount >= 0) || !std::isfinite(reference.amount))
      throw invalid_argument("bad reference budget");
    if (budget_kind == BudgetKind::Samples && reference.amount != std::floor(reference.amount))
      throw invalid_argument("the reference's sample count must be a whole number");
  }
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

StudyResult run_study(const StudySpec& spec) {
  spec.validate();
  Timer total;
  SceneData data = load_gltf(spec.scene);
  const Camera* cam = &data.cameras.front();
  if (!spec.camera.empty()) {
    cam = nullptr;
    for (const Camera& c : data.cameras)
      if (c.name == spec.camera) cam = &c;
    if (!cam) throw invalid_argument("no camera named '" + spec.camera + "' in " + spec.scene);
  }
  const Camera camera_data = *cam;
  const double aspect = camera_data.aspect > 0 ? camera_data.aspect : 1.0;
  int width = spec.width, height = spec.height;
  if (!height) height = std::max(1, static_cast<int>(std::lround(width / aspect)));
  if (!width) width = std::max(1, static_cast<int>(std::lround(height * aspect)));
  Scene scene(std::move(data), spec.traversal);
  PerspectiveCamera camera(camera_data, width, height);

  StudyResult result;
  result.spec = spec;
  result.width = width;
  result.height = height;
  const bool seconds_mode = spec.budget_kind == BudgetKind::Seconds;
  const double ref_amount =
      spec.reference.amount > 0 ? spec.reference.amount : 20 * largest(spec.budgets);
  const bool render_ref = spec.reference.kind == ReferenceSpec::Kind::Render;

  // A reference file is read before any render, so that a bad one fails at once.
  std::optional<Reference> file_ref;
  if (spec.reference.kind == ReferenceSpec::Kind::File)
    file_ref = reference_from_file(spec.reference.file, width, height);

  // Progress in budget units (seconds, or samples per pixel as a proxy for time).
  double units = render_ref ? ref_amount : 0;
  for (double b : spec.budgets)
    units += b * spec.repeats * static_cast<double>(spec.variants.size());
  const size_t renders =
      spec.budgets.size() * spec.variants.size() * spec.repeats + (render_ref ? 1 : 0);
  size_t done = 0;
  Progress progress("study", units, spec.quiet);
  auto label = [&] { return "study " + std::to_string(done) + "/" + std::to_string(renders); };
  progress.set_label(label());

  Reference ref;
  ReferenceInfo& info = result.reference_info;
  if (spec.reference.kind == ReferenceSpec::Kind::Analytic) {
    ref.image = {
        width, height,
        std::vector<double>(static_cast<size_t>(width) * height * 3, spec.reference.value)};
    ref.variance.assign(ref.image.v.size(), 0.0);
    info.kind = "analytic";
    info.description =
        "analytic: " + fixed(spec.reference.value, 6) + " W m^-2 sr^-1 in every pixel (no noise)";
  } else if (spec.reference.kind == ReferenceSpec::Kind::File) {
    ref = std::move(*file_ref);
    info.kind = "file";
    info.noise_known = ref.noise_known;
    info.description = spec.reference.file +
                       (ref.noise_known ? " (noise from its variance layer)"
                                        : " (no variance layer: its own noise is unknown and "
                                          "counts as error)");
  } else {
    // path, MIS, Russian roulette. The independent sampler, so that the film's variance of
    // the mean (sample variance / n) is an honest estimate of the reference's own noise (for
    // a low-discrepancy sampler it overstates it).
    RenderOptions o;
    o.method = Method::Path;
    o.sampler = SamplerKind::Independent;
    o.seed = spec.seed + kReferenceSeedOffset;
    o.max_depth = spec.reference.max_depth;
    o.quiet = true;
    if (seconds_mode)
      o.time_budget = ref_amount;
    else
      o.spp = static_cast<uint32_t>(ref_amount);
    Timer t;
    RenderResult r = render(scene, camera, o);
    info.seconds = t.seconds();
    info.spp = static_cast<double>(r.samples_per_pixel);
    ref.image = film_rgb(r.film);
    ref.variance = film_variance(r.film);
    info.kind = "render";
    info.description = "path (MIS, Russian roulette, independent sampler), " + fixed(info.spp, 8) +
                       " spp in " + fixed(info.seconds, 4) + " s, seed " + std::to_string(o.seed);
    ++done;
    progress.set_label(label());
    progress.add(ref_amount);
  }
  result.reference_image = ref.image;
  for (size_t i = 0; i < ref.variance.size(); ++i) {
    info.noise += ref.variance[i] / static_cast<double>(ref.variance.size());
    info.mean += ref.image.v[i] / static_cast<double>(ref.variance.size());
  }

  for (const Variant& variant : spec.variants)
    for (double budget : spec.budgets) {
      Row row;
      row.variant = variant.label;
      row.method = std::string(method_name(variant.options.method));
      row.param = variant.param;
      row.value = variant.value;
      row.budget = budget;
      std::vector<Rgb> images;
      row.seconds_min = INFINITY;
      for (int r = 0; r < spec.repeats; ++r) {
        RenderOptions o = variant.options;
        o.seed = spec.seed + static_cast<uint64_t>(r);
        o.quiet = true;
        o.layers = FilmLayers{};
        if (seconds_mode)
          o.time_budget = budget;
        else
          o.spp = static_cast<uint32_t>(budget), o.time_budget = 0;
        Timer t;
        // As `caustic render` does: the scene analysis decides the maps (auto|on|off), and
        // its time counts as part of the render's.
        Stats plan;
        plan_maps(scene, camera, o, variant.maps, plan);
        RenderResult rr = render(scene, camera, o);
        const double s =
            t.seconds();  // analysis + the whole render() call: shooting, caches, image pass
        rr.stats.merge(plan);
        row.seconds += s / spec.repeats;
        row.seconds_min = std::min(row.seconds_min, s);
        row.seconds_max = std::max(row.seconds_max, s);
        row.spp += static_cast<double>(rr.samples_per_pixel) / spec.repeats;
        for (const PassTime& p : pass_times(rr.stats)) {
          auto it = std::find_if(row.passes.begin(), row.passes.end(),
                                 [&](const PassTime& q) { return q.name == p.name; });
          if (it == row.passes.end())
            row.passes.push_back({p.name, p.seconds / spec.repeats});
          else
            it->seconds += p.seconds / spec.repeats;
        }
        images.push_back(film_rgb(rr.film));
        ++done;
        progress.set_label(label());
        progress.add(budget);
      }
      row.err = error_figures(images, ref);
      row.efficiency = row.err.mse > 0 ? 1.0 / (row.err.mse * row.seconds) : 0.0;
      row.error_map = per_pixel_mse(images, ref);
      row.first_image = std::move(images.front());
      result.rows.push_back(std::move(row));
    }
  progress.finish();
  mark_pareto(result.rows);
  result.total_seconds = total.seconds();
  return result;
}

}  // namespace caustic::study
