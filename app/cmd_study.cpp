// caustic study: flags into a StudySpec (or a preset), then study/ runs and reports.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "app/common.h"
#include "study/params.h"
#include "study/presets.h"
#include "study/report.h"
#include "study/study.h"

namespace caustic::app {

using cli::UsageError;
namespace fs = std::filesystem;

namespace {

std::vector<double> parse_budgets(const std::string& flag, const std::string& list, bool whole) {
  std::vector<double> out;
  std::vector<std::string> items;
  try {
    items = study::split_list(list);
  } catch (const std::invalid_argument& e) {
    throw UsageError(flag + ": " + e.what());
  }
  for (const std::string& item : items) {
    char* end = nullptr;
    double x = std::strtod(item.c_str(), &end);
    const double lo = whole ? 1 : 1e-3, hi = whole ? 1e7 : 1e6;
    if (*end != 0 || !std::isfinite(x) || x < lo || x > hi || (whole && x != std::floor(x)))
      throw UsageError(
          flag + ": expected " +
          (whole ? "whole numbers of samples in [1, 10000000]" : "seconds in [0.001, 1000000]") +
          ", got '" + item + "'");
    out.push_back(x);
  }
  return out;
}

std::vector<Method> parse_methods(const std::string& list) {
  std::vector<Method> out;
  try {
    for (const std::string& name : study::split_list(list)) out.push_back(parse_method(name));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--methods: ") + e.what());
  }
  return out;
}

std::string scenes_dir() { return fs::path(default_scene()).parent_path().parent_path().string(); }

/// The variants: a preset's, or --methods crossed with --param's values.
study::StudySpec study_variants(const cli::Args& args, const CommonOptions& common) {
  study::StudySpec spec;
  if (auto preset_name = args.get("--preset")) {
    for (const char* f : {"--methods", "--param"})
      if (args.has(f))
        throw UsageError(std::string(f) +
                         " cannot be combined with --preset (the preset fixes it)");
    if (!args.positionals().empty())
      throw UsageError("a SCENE cannot be combined with --preset (the preset fixes it)");
    spec = parse_choice("--preset", *preset_name,
                        [](const std::string& n) { return study::preset(n, scenes_dir()); });
    if (args.has("--sampler"))
      for (study::Variant& v : spec.variants) v.options.sampler = common.sampler;
    return spec;
  }
  spec.scene = common.scene;
  spec.title = "caustic study";
  RenderOptions base;
  base.sampler = common.sampler;
  const std::vector<Method> methods = parse_methods(args.text("--methods", "path"));
  std::string param;
  std::vector<std::string> values;
  if (auto p = args.get("--param")) {
    size_t eq = p->find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == p->size())
      throw UsageError("--param: expected NAME=V1,V2,... (e.g. photons=10k,40k,160k), got '" + *p +
                       "'");
    param = p->substr(0, eq);
    try {
      values = study::split_list(p->substr(eq + 1));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--param: ") + e.what());
    }
  }
  spec.variants = parse_choice("--param", param, [&](const std::string& name) {
    return study::make_variants(methods, base, name, values);
  });
  spec.budgets = {0.5, 1, 2, 4};
  return spec;
}

void study_budgets(const cli::Args& args, study::StudySpec& spec) {
  if (args.has("--budgets") && args.has("--spp-budgets"))
    throw UsageError("--budgets and --spp-budgets exclude each other");
  if (auto b = args.get("--budgets")) {
    spec.budget_kind = study::BudgetKind::Seconds;
    spec.budgets = parse_budgets("--budgets", *b, false);
  }
  if (auto b = args.get("--spp-budgets")) {
    spec.budget_kind = study::BudgetKind::Samples;
    spec.budgets = parse_budgets("--spp-budgets", *b, true);
  }
}

void check_reference_flags(const cli::Args& args, bool seconds_mode) {
  int reference_flags = args.has("--reference") + args.has("--analytic");
  if (reference_flags > 1) throw UsageError("--reference and --analytic exclude each other");
  if (reference_flags && (args.has("--reference-time") || args.has("--reference-spp")))
    throw UsageError(
        "--reference-time and --reference-spp are for a rendered reference; drop them with "
        "--reference or --analytic");
  if (args.has("--reference-time") && !seconds_mode)
    throw UsageError(
        "--reference-time is for --budgets (seconds); with --spp-budgets use --reference-spp");
  if (args.has("--reference-spp") && seconds_mode)
    throw UsageError(
        "--reference-spp is for --spp-budgets; with --budgets (seconds) use --reference-time");
}

void study_reference(const cli::Args& args, study::StudySpec& spec) {
  check_reference_flags(args, spec.budget_kind == study::BudgetKind::Seconds);
  if (auto ref = args.get("--reference")) {
    if (!fs::is_regular_file(*ref)) throw UsageError("--reference: '" + *ref + "' does not exist");
    spec.reference = {study::ReferenceSpec::Kind::File, *ref, 0, 0};
  } else if (args.has("--analytic")) {
    spec.reference = {study::ReferenceSpec::Kind::Analytic, "", args.real("--analytic", 0, 0, 1e30),
                      0};
  } else if (spec.reference.kind ==
             study::ReferenceSpec::Kind::Render) {  // a preset's analytic answer stays
    if (args.has("--reference-time"))
      spec.reference.amount = args.real("--reference-time", 0, 1e-3, 1e7);
    else if (args.has("--reference-spp"))
      spec.reference.amount = static_cast<double>(args.integer("--reference-spp", 0, 1, 100000000));
    else if (args.has("--budgets") || args.has("--spp-budgets"))
      spec.reference.amount = 0;  // 20 x the largest of the new budgets
  } else if (args.has("--reference-time") || args.has("--reference-spp")) {
    throw UsageError("--reference-time / --reference-spp: preset '" + args.text("--preset", "") +
                     "' has an analytic reference");
  }
}

}  // namespace

StudyRequest parse_study(const cli::Args& args) {
  StudyRequest r;
  r.common = parse_common(args);
  const CommonOptions& common = r.common;
  study::StudySpec& spec = r.spec;
  spec = study_variants(args, common);
  study_budgets(args, spec);
  spec.repeats = static_cast<int>(
      args.integer("--repeats", args.has("--preset") ? spec.repeats : 4, 2, 10000));
  if (args.has("--seed")) spec.seed = common.seed;
  spec.quiet = common.quiet;
  if (args.has("--width") || args.has("--height")) {
    // one of them alone: the other from the camera's aspect ratio
    spec.width = common.width;
    spec.height = common.height;
  }
  if (common.camera) spec.camera = *common.camera;
  study_reference(args, spec);
  spec.traversal = common.traversal;
  r.out = args.text("--out", "study");
  check_output_folder("--out", r.out);
  try {
    spec.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return r;
}

std::vector<std::string_view> study_flag_names() {
  return join({{"--preset", "--methods", "--budgets", "--spp-budgets", "--repeats", "--reference",
                "--analytic", "--reference-time", "--reference-spp", "--param", "--out"},
               common_flag_names()});
}

int cmd_study(const std::vector<std::string>& argv) {
  const auto specs = command_flags("study", study_flag_names());
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::string text = cli::format_help(
        "caustic study [SCENE] [options]   |   caustic study --preset NAME [options]",
        "Renders each method R times per budget and measures, against a reference, MSE, bias^2 and "
        "variance\n"
        "(MSE = bias^2 + variance is computed from its parts and checked), efficiency 1/(MSE x "
        "time) and the\n"
        "time per pass. Writes study.csv, study.json and report.html (plots, images, error maps) "
        "to --out.\n"
        "Radiance is in W m^-2 sr^-1, squared errors in (W m^-2 sr^-1)^2. SCENE defaults to the "
        "shipped\n"
        "Cornell box. See docs/study.md.",
        specs);
    text += "\npresets:\n";
    for (const auto& p : study::presets())
      text += "  " + p.name + std::string(20 - std::min<size_t>(18, p.name.size()), ' ') +
              p.summary + "\n";
    std::fputs(text.c_str(), stdout);
    return 0;
  }

  const StudyRequest request = parse_study(args);
  const CommonOptions& common = request.common;
  const study::StudySpec& spec = request.spec;
  const std::string& out = request.out;
  ThreadLimit threads(common.threads);
  study::StudyResult result;
  try {
    result = study::run_study(spec);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  study::write_report(out, result);
  if (!spec.quiet) {
    std::fprintf(stderr, "%s", study::summary_table(result).c_str());
    std::fprintf(stderr, "reference: %s; its noise %.4g (W m^-2 sr^-1)^2\n",
                 result.reference_info.description.c_str(), result.reference_info.noise);
    std::fprintf(
        stderr, "study: %zu renders in %.1f s; wrote %s/study.csv, study.json, report.html\n",
        result.rows.size() * static_cast<size_t>(spec.repeats), result.total_seconds, out.c_str());
  }
  return 0;
}

}  // namespace caustic::app
