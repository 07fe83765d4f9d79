#include "integrators/common/path_params.h"

namespace haze {

std::vector<ParamSpec> PathLengthParams() {
  using T = ParamSpec::Type;
  return {
      {"max_depth",
       T::kInt,
       "-1",
       -1,
       1e7,
       {},
       "maximum scattering events, surface + volume (-1: unlimited)"},
      {"rr_depth", T::kInt, "3", 0, 1e7, {}, "scattering events before Russian roulette starts"},
  };
}

}  // namespace haze
