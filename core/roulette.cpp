#include "core/roulette.h"

#include <stdexcept>
#include <string>

namespace caustic {

Termination parse_termination(std::string_view name) {
  if (name == "rr") return Termination::RussianRoulette;
  if (name == "fractional") return Termination::Fractional;
  throw std::invalid_argument("unknown termination '" + std::string(name) +
                              "' (expected rr or fractional)");
}

std::string_view termination_name(Termination t) {
  return t == Termination::Fractional ? "fractional" : "rr";
}

}  // namespace caustic
