// The bias-and-variance suite (study/): its estimators on synthetic data with known answers;
// path on the a = 0.5 furnace (bias² within noise of 0, variance ∝ 1/N); the termination
// preset detecting fractional termination's bias; MSE = bias² + variance on the reported
// figures; the report rendering in headless Chromium without console errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "cli_util.h"
#include "render_util.h"
#include "stats.h"
#include "study/params.h"
#include "study/presets.h"
#include "study/report.h"
#include "study/study.h"

namespace caustic {
namespace {

using study::BudgetKind;
using study::ReferenceSpec;
using study::StudySpec;

const std::string kScenes = std::string(CAUSTIC_SOURCE_DIR) + "/scenes";

/// Normal critical value for a two-sided test at level alpha (bisection on erfc).
double z_critical(double alpha) {
  double lo = 0, hi = 20;
  for (int i = 0; i < 200; ++i) {
    double mid = (lo + hi) / 2;
    (test::z_two_sided_p(mid) > alpha ? lo : hi) = mid;
  }
  return lo;
}

// Synthetic repeats x = mu + b + N(0, sigma²) against a reference mu (+ its own noise of
// known variance v): the estimators must find b², sigma² and their sum. alpha = 0.001 per
// figure (z against the reported standard error).
TEST(StudyMetrics, RecoverKnownBiasAndVarianceWithReferenceNoise) {
  const int w = 64, h = 64, repeats = 4;
  const double b = 0.3, sigma = 0.5, v_ref = 0.04;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  study::Reference ref;
  ref.image = {w, h, {}};
  std::vector<double> mu;
  for (int i = 0; i < w * h * 3; ++i) {
    mu.push_back(1.0 + 0.5 * std::sin(i * 0.01));
    ref.image.v.push_back(mu.back() + std::sqrt(v_ref) * n01(rng));
    ref.variance.push_back(v_ref);
  }
  std::vector<study::Rgb> reps(repeats, study::Rgb{w, h, {}});
  for (auto& r : reps)
    for (double m : mu) r.v.push_back(m + b + sigma * n01(rng));
  study::ErrorFigures f = study::error_figures(reps, ref);
  const double zc = z_critical(0.001);
  EXPECT_LT(std::fabs(f.bias2 - b * b), zc * f.bias2_stderr) << f.bias2 << " ± " << f.bias2_stderr;
  EXPECT_LT(std::fabs(f.variance - sigma * sigma), zc * f.variance_stderr) << f.variance;
  EXPECT_LT(f.bias2_stderr, 0.01);  // power: a 10 % error in b² would be caught
  EXPECT_NEAR(f.mse, f.bias2 + f.variance, 1e-12 * f.mse);
  EXPECT_NEAR(f.reference_noise, v_ref, 1e-12);
  // Unbiased: the same data with b = 0 gives bias² within noise of 0.
  for (auto& r : reps)
    for (double& x : r.v) x -= b;
  study::ErrorFigures g = study::error_figures(reps, ref);
  EXPECT_LT(std::fabs(g.bias2_z), zc) << g.bias2 << " ± " << g.bias2_stderr;
}

using study::loglog_slope;

// The study's slope fit (study/metrics.h) on hand-made points: y = 3 x^-2/3 exactly, a
// two-point line, points skipped for x or y <= 0, and NaN without two usable points. Able to
// fail: a fit on x and y, not their logs, gives a slope of about -0.27 on the first set.
TEST(StudyMetrics, LoglogSlopeOnKnownPoints) {
  std::vector<double> x = {1, 2, 4, 8}, y;
  for (double v : x) y.push_back(3 * std::pow(v, -2.0 / 3.0));
  EXPECT_NEAR(loglog_slope(x, y), -2.0 / 3.0, 1e-12);
  EXPECT_NEAR(loglog_slope({1, 10}, {5, 50}), 1.0, 1e-12);
  EXPECT_NEAR(loglog_slope({1, 2, 4, 8}, {1, 0, 1, -3}), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(loglog_slope({1, 2}, {1, 0})));
  EXPECT_TRUE(std::isnan(loglog_slope({2, 2, 2}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(loglog_slope({}, {})));
}

// Per-variant slopes of MSE and bias² against seconds, from the rows (study/report.h).
TEST(StudyReport, TimeSlopesPerVariant) {
  study::StudyResult r;
  for (double t : {1.0, 2.0, 4.0}) {
    study::Row a;
    a.variant = "one";
    a.seconds = t;
    a.err.mse = 0.5;  // flat: bias dominates
    a.err.bias2 = 0.5;
    r.rows.push_back(a);
    study::Row b = a;
    b.variant = "two";
    b.err.mse = 2 / t;
    b.err.bias2 = 1 / (t * t);
    r.rows.push_back(b);
  }
  const auto slopes = study::time_slopes(r);
  ASSERT_EQ(slopes.size(), 2u);
  EXPECT_EQ(slopes[0].variant, "one");
  EXPECT_NEAR(slopes[0].mse, 0.0, 1e-12);
  EXPECT_NEAR(slopes[1].mse, -1.0, 1e-12);
  EXPECT_NEAR(slopes[1].bias2, -2.0, 1e-12);
  EXPECT_EQ(slopes[1].budgets, 3);
  EXPECT_NE(study::summary_table(r).find("log-log slope"), std::string::npos);
}

// path on the a = 0.5 furnace (exact radiance 2), independent sampler so that the 1/N law is
// exact (a low-discrepancy sampler may do better). bias²: two-sided z-test, alpha = 0.01 Sidak
// over the 5 budgets, with power to see a 1 % radiance bias. Variance: log-log slope -1 ± 0.1.
TEST(Study, PathOnFurnaceIsUnbiasedAndVarianceFallsAsOneOverN) {
  StudySpec spec;
  spec.scene = test::scene_path("furnace-0.5");
  spec.width = spec.height = 32;
  RenderOptions base;
  base.sampler = SamplerKind::Independent;
  spec.variants = study::make_variants({Method::Path}, base, "", {});
  spec.budget_kind = BudgetKind::Samples;
  spec.budgets = {2, 4, 8, 16, 32};
  spec.repeats = 8;
  spec.reference = {ReferenceSpec::Kind::Analytic, "", 2.0, 0};
  spec.quiet = true;
  study::StudyResult r = study::run_study(spec);
  ASSERT_EQ(r.rows.size(), 5u);
  const double zc = z_critical(test::sidak(0.01, 5));
  std::vector<double> n, var;
  for (const study::Row& row : r.rows) {
    EXPECT_LT(std::fabs(row.err.bias2_z), zc)
        << row.budget << " spp: bias2 " << row.err.bias2 << " ± " << row.err.bias2_stderr;
    std::printf(
        "furnace 0.5, path, %g spp: bias2 %.3g ± %.3g, variance %.4g ± %.2g (W m^-2 sr^-1)^2\n",
        row.budget, row.err.bias2, row.err.bias2_stderr, row.err.variance, row.err.variance_stderr);
    EXPECT_DOUBLE_EQ(row.spp, row.budget);
    n.push_back(row.spp);
    var.push_back(row.err.variance);
  }
  // Power: at the largest budget a uniform bias of 1 % (0.02, bias² 4e-4) would be detected.
  EXPECT_LT(zc * r.rows.back().err.bias2_stderr, 0.02 * 0.02);
  const double slope = loglog_slope(n, var);
  EXPECT_NEAR(slope, -1.0, 0.1) << "variance against samples per pixel";
  std::printf("variance slope %.4f\n", slope);
}

// The termination preset as shipped, at 32 x 32 and an equal-sample budget of 4 spp (for a
// deterministic outcome): fractional termination's bias² > 0 at alpha = 0.001 (one-sided
// z-test), Russian roulette's bias² within noise of 0 (two-sided, alpha = 0.01).
TEST(Study, TerminationPresetDetectsFractionalBias) {
  StudySpec spec = study::preset("termination", kScenes);
  spec.width = spec.height = 32;
  spec.budget_kind = BudgetKind::Samples;
  spec.budgets = {4};
  spec.quiet = true;
  study::StudyResult r = study::run_study(spec);
  ASSERT_EQ(r.rows.size(), 2u);
  const study::Row& rr = r.rows[0];
  const study::Row& frac = r.rows[1];
  ASSERT_EQ(rr.value, "rr");
  ASSERT_EQ(frac.value, "fractional");
  EXPECT_LT(std::fabs(rr.err.bias2_z), z_critical(0.01))
      << rr.err.bias2 << " ± " << rr.err.bias2_stderr;
  EXPECT_LT(frac.err.bias2_p, 0.001) << frac.err.bias2 << " ± " << frac.err.bias2_stderr;
  // The lost energy: paths stop once 0.95^k < 0.01, i.e. after 90 bounces, so the image falls
  // short of 20 by about 20 x 0.95^90 = 0.198 (bias² 0.039).
  EXPECT_NEAR(frac.err.mean - 20, -20 * std::pow(0.95, 90), 0.05);
  std::printf(
      "termination: rr bias2 %.3g ± %.3g (z %.2f); fractional bias2 %.4g ± %.2g (z %.1f), mean "
      "%.4f\n",
      rr.err.bias2, rr.err.bias2_stderr, rr.err.bias2_z, frac.err.bias2, frac.err.bias2_stderr,
      frac.err.bias2_z, frac.err.mean);
}

// The radiosity preset as shipped (its floor view of cornell-diffuse), at 24 x 24 and 4 spp,
// with four of its variants: the meshing bias, radiosity's bias² at 256 texels, is significant
// (one-sided z-test, alpha = 0.001) and falls significantly by 4096 texels (z > 3 on the
// difference); path's bias² is within noise of 0 (two-sided, alpha = 0.01). Measured: 4.7e-4 +-
// 3.8e-5 and 2.6e-5 +- 2.6e-5.
TEST(Study, RadiosityPresetShowsTheMeshingBias) {
  StudySpec spec = study::preset("radiosity", kScenes);
  std::vector<study::Variant> kept;
  for (const study::Variant& v : spec.variants)
    if (v.label == "radiosity lightmap-texels=256" || v.label == "radiosity lightmap-texels=4096" ||
        v.label == "path")
      kept.push_back(v);
  ASSERT_EQ(kept.size(), 3u);
  spec.variants = kept;
  spec.width = spec.height = 24;
  spec.budgets = {4};
  spec.reference.amount = 1024;
  spec.quiet = true;
  const study::StudyResult r = study::run_study(spec);
  ASSERT_EQ(r.rows.size(), 3u);
  const study::ErrorFigures &coarse = r.rows[0].err, &fine = r.rows[1].err, &path = r.rows[2].err;
  std::printf(
      "radiosity bias2: 256 texels %.3g +- %.2g, 4096 texels %.3g +- %.2g; path %.3g +- "
      "%.2g\n",
      coarse.bias2, coarse.bias2_stderr, fine.bias2, fine.bias2_stderr, path.bias2,
      path.bias2_stderr);
  EXPECT_LT(coarse.bias2_p, 0.001);
  const double z =
      (coarse.bias2 - fine.bias2) /
      std::sqrt(coarse.bias2_stderr * coarse.bias2_stderr + fine.bias2_stderr * fine.bias2_stderr);
  EXPECT_GT(z, 3);
  EXPECT_LT(std::fabs(path.bias2_z), z_critical(0.01));
}

// MSE = bias² + variance on what the tool reports (JSON and CSV), each computed from its own
// estimator, on a rendered (noisy) reference and two methods.
TEST(Study, DecompositionHoldsOnReportedFigures) {
  StudySpec spec;
  spec.scene = test::scene_path("cornell-diffuse");
  spec.width = spec.height = 32;
  spec.variants = study::make_variants({Method::Path, Method::Light}, RenderOptions{}, "", {});
  spec.budget_kind = BudgetKind::Samples;
  spec.budgets = {1, 4};
  spec.repeats = 3;
  spec.reference.amount = 64;
  spec.quiet = true;
  study::StudyResult r = study::run_study(spec);
  nlohmann::json j = study::to_json(r);
  ASSERT_EQ(j["rows"].size(), 4u);
  EXPECT_GT(j["reference"]["noise"].get<double>(), 0);
  for (const auto& row : j["rows"]) {
    const double mse = row["mse"], b2 = row["bias2"], var = row["variance"];
    EXPECT_GT(var, 0);
    EXPECT_NEAR(mse, b2 + var, 1e-9 * std::max(std::fabs(mse), var)) << row["variant"];
    EXPECT_DOUBLE_EQ(row["residual"].get<double>(), mse - (b2 + var));
  }
  // The CSV carries the same figures (9 significant digits).
  std::istringstream csv(study::to_csv(r));
  std::string header, line;
  std::getline(csv, header);
  int lines = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::istringstream cs(line);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    const double mse = std::stod(cells[10]), b2 = std::stod(cells[13]), var = std::stod(cells[17]);
    EXPECT_NEAR(mse, b2 + var, 1e-7 * std::max(std::fabs(mse), var)) << line;
    ++lines;
  }
  EXPECT_EQ(lines, 4);
}

/// Non-void HTML/SVG elements are closed in order. Returns "" or the first problem.
std::string tag_balance(const std::string& html) {
  static const std::vector<std::string> kVoid = {"meta",  "img",  "br",      "hr",
                                                 "input", "link", "!doctype"};
  std::vector<std::string> stack;
  for (size_t i = html.find('<'); i != std::string::npos; i = html.find('<', i + 1)) {
    size_t end = html.find('>', i);
    if (end == std::string::npos) return "unterminated tag";
    std::string tag = html.substr(i + 1, end - i - 1);
    if (tag.empty()) return "empty tag";
    const bool closing = tag[0] == '/', self = tag.back() == '/';
    std::string name = tag.substr(
        closing ? 1 : 0, tag.find_first_of(" \t\n/>", closing ? 1 : 0) - (closing ? 1 : 0));
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (self || std::find(kVoid.begin(), kVoid.end(), name) != kVoid.end()) continue;
    if (!closing) {
      stack.push_back(name);
    } else {
      if (stack.empty() || stack.back() != name)
        return "</" + name + "> does not close <" + (stack.empty() ? "" : stack.back()) + ">";
      stack.pop_back();
    }
  }
  return stack.empty() ? "" : "<" + stack.back() + "> never closed";
}

// The report: balanced HTML with one <svg> per figure, and headless Chromium renders it (all
// figures in the DOM) with no console message (a script error or a missing image would log one).
TEST(StudyReport, RendersInHeadlessChromiumWithoutConsoleErrors) {
  StudySpec spec;
  spec.scene = test::scene_path("furnace-0.5");
  spec.width = spec.height = 16;
  spec.variants =
      study::make_variants({Method::Path}, RenderOptions{}, "termination", {"rr", "fractional"});
  spec.budget_kind = BudgetKind::Samples;
  spec.budgets = {1, 2};
  spec.repeats = 2;
  spec.reference = {ReferenceSpec::Kind::Analytic, "", 2.0, 0};
  spec.quiet = true;
  study::StudyResult r = study::run_study(spec);
  test::TempDir dir("caustic-study-report");
  study::write_report((dir.path() / "out").string(), r);
  const std::string html = test::slurp(dir.path() / "out/report.html");
  ASSERT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(tag_balance(html), "");
  size_t svgs = 0;
  for (size_t i = html.find("<svg"); i != std::string::npos; i = html.find("<svg", i + 1)) ++svgs;
  EXPECT_EQ(svgs, study::figure_names().size());
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"),
            html.find("http://www.w3.org/2000/svg"));  // only the SVG namespace
  EXPECT_EQ(html.find("https://"), std::string::npos);
  // Every image the report shows exists (Chromium does not log a missing file:// image).
  int images = 0;
  for (size_t i = html.find("src=\""); i != std::string::npos;
       i = html.find("src=\"", i + 1), ++images) {
    const std::string src = html.substr(i + 5, html.find('"', i + 5) - i - 5);
    EXPECT_TRUE(test::fs::is_regular_file(dir.path() / "out" / src)) << src;
  }
  EXPECT_EQ(images, 1 + 2 * static_cast<int>(
                                r.rows.size()));  // reference, then image and error map per row

  test::TempDir profile("caustic-chromium");
  const test::fs::path dom = dir.path() / "dom.html", log = dir.path() / "chromium.log";
  const std::string cmd =
      "timeout 60 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--user-data-dir='" +
      profile.path().string() +
      "' --enable-logging=stderr --v=0 "
      "--dump-dom 'file://" +
      (dir.path() / "out/report.html").string() + "' > '" + dom.string() + "' 2> '" + log.string() +
      "'";
  const int status = std::system(cmd.c_str());
  ASSERT_EQ(status, 0) << "chromium failed or timed out: " << test::slurp(log);
  const std::string rendered = test::slurp(dom), messages = test::slurp(log);
  size_t dom_svgs = 0;
  for (size_t i = rendered.find("<svg"); i != std::string::npos; i = rendered.find("<svg", i + 1))
    ++dom_svgs;
  EXPECT_EQ(dom_svgs, study::figure_names().size());
  for (const std::string& id : study::figure_names())
    EXPECT_NE(rendered.find("id=\"" + id + "\""), std::string::npos) << id;
  EXPECT_EQ(messages.find("CONSOLE"), std::string::npos) << messages;
  EXPECT_EQ(messages.find("Uncaught"), std::string::npos) << messages;
  EXPECT_EQ(messages.find("Failed to load"), std::string::npos) << messages;
}

TEST(StudyParams, ValidateNamesValuesAndMethods) {
  RenderOptions o;
  o.method = Method::Pm;
  study::apply_param(o, "photons", "40k");
  EXPECT_EQ(o.pm.global_photons, 40000u);
  study::apply_param(o, "gather-rays", "8x32");
  EXPECT_EQ(o.pm.gather_theta * o.pm.gather_phi, 256u);
  EXPECT_THROW(study::apply_param(o, "photons", "4.5k7"), std::invalid_argument);
  // A study leaves the pass sizes to the budget (as caustic render without the flags) except
  // a swept count, which is given (passes/pass_size.h).
  {
    RenderOptions base;
    auto v = study::make_variants({Method::Pm}, base, "", {});
    EXPECT_TRUE(v[0].options.budget_sized.global_photons && v[0].options.budget_sized.spp);
    v = study::make_variants({Method::Pm}, base, "photons", {"10k"});
    EXPECT_FALSE(v[0].options.budget_sized.global_photons);
    EXPECT_TRUE(v[0].options.budget_sized.caustic_photons);
    v = study::make_variants({Method::Pm}, base, "caustic-photons", {"10k"});
    EXPECT_TRUE(v[0].options.budget_sized.global_photons);
    EXPECT_FALSE(v[0].options.budget_sized.caustic_photons);
  }
  EXPECT_THROW(study::apply_param(o, "termination", "rr"), std::invalid_argument);  // path only
  EXPECT_THROW(study::apply_param(o, "colour", "1"), std::invalid_argument);
  o.method = Method::Path;
  EXPECT_THROW(study::apply_param(o, "termination", "sometimes"), std::invalid_argument);
  EXPECT_THROW(study::make_variants({Method::Path}, o, "sampler", {"sobol", "sobol"}),
               std::invalid_argument);
  o.method = Method::Sppm;
  study::apply_param(o, "passes", "3");
  EXPECT_EQ(o.passes, 3u);
  study::apply_param(o, "alpha", "0.5");
  EXPECT_EQ(o.alpha, 0.5);
  EXPECT_THROW(study::apply_param(o, "alpha", "0"), std::invalid_argument);
  EXPECT_THROW(study::apply_param(o, "alpha", "1.5"), std::invalid_argument);
  EXPECT_THROW(study::apply_param(o, "passes", "0"), std::invalid_argument);
  o.method = Method::Path;
  EXPECT_THROW(study::apply_param(o, "passes", "2"), std::invalid_argument);
  for (const auto& p : study::presets())
    EXPECT_NO_THROW(study::preset(p.name, kScenes).validate()) << p.name;
}

}  // namespace
}  // namespace caustic
