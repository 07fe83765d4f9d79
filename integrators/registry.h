// The explicit table of job types (integrators/registry.cpp). Each entry
// names its parameters with defaults and ranges; `haze list` prints them and
// unknown or out-of-range values are refused before any work starts.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "integrators/integrator.h"
#include "mstables/table_set.h"

namespace haze {

struct ParamSpec {
  enum class Type { kInt, kReal, kBool, kChoice };
  std::string name;
  Type type = Type::kReal;
  std::string default_value;       // as typed on the command line
  double lo = -1e300, hi = 1e300;  // inclusive range for numbers
  std::vector<std::string> choices;
  std::string doc;
};

/// Resolved parameter values of one job, every spec present.
class IntegratorParams {
 public:
  double Real(const std::string& name) const;
  int Int(const std::string& name) const;
  bool Bool(const std::string& name) const;
  const std::string& Choice(const std::string& name) const;
  nlohmann::json ToJson() const;
  void Set(const std::string& name, nlohmann::json value) { values_[name] = std::move(value); }

 private:
  const nlohmann::json& At(const std::string& name) const;
  std::map<std::string, nlohmann::json> values_;
};

using IntegratorFactory =
    std::function<std::unique_ptr<Integrator>(const Scene&, const RenderSettings&, const IntegratorParams&)>;

struct IntegratorEntry {
  std::string name;
  std::string summary;
  std::vector<ParamSpec> params;    // includes the common min_order / max_order
  std::vector<std::string> stages;  // pipeline nodes it uses, e.g. {"gather"}
  bool uses_ms_tables = false;
  bool uses_point_tables = true;    // with uses_ms_tables: false if no point tables are read
  bool uses_segment_tables = true;  // ... no segment tables
  // ... false if the integrator has no surface branch rendering light that
  // the boundary reflects just before the camera-side event (vrl_ms has):
  // its half-space gains then carry that light (HalfspaceGainDefinition).
  bool renders_boundary_reflections = true;
  bool measures_flux = false;  // can splat into a flux-meter camera (light tracers)
  // Debug layers it writes (FilmLayout extras, e.g. one estimator's share
  // after MIS); k-th name = extra index k of PassImage::AddContribution.
  std::vector<std::string> extra_layers;
  IntegratorFactory factory;
};

const std::vector<IntegratorEntry>& IntegratorTable();
/// Throws std::invalid_argument listing the known names.
const IntegratorEntry& FindIntegrator(const std::string& name);
/// Applies "key=value" overrides to the defaults. Throws std::invalid_argument
/// naming the parameter and the allowed ones, or the allowed range.
IntegratorParams ResolveParams(const IntegratorEntry& entry,
                               const std::map<std::string, std::string>& overrides);
/// Parameters shared by every integrator.
std::vector<ParamSpec> CommonParams();
/// Parameters of the tables stage, added to entries with uses_ms_tables.
std::vector<ParamSpec> TableParams();
/// The tables stage's options for a table method from its entry (which
/// sources it reads) and resolved parameters (grid left at its default; the
/// table seed is fixed).
TableOptions TableOptionsFor(const IntegratorEntry& entry, const IntegratorParams& params);
/// Text for `haze list`.
std::string DescribeIntegrators();

}  // namespace haze
