#include "integrators/registry.h"

#include <sstream>
#include <stdexcept>

#include "integrators/bdpt/bdpt.h"
#include "integrators/lighttrace/lighttrace.h"
#include "integrators/upbp/upbp.h"
#include "integrators/volpath/volpath.h"
#include "integrators/vrl/vrl.h"

namespace haze {

std::vector<ParamSpec> TableParams() {
  using T = ParamSpec::Type;
  return {
      {"ms_order", T::kInt, "3", 2, 64, {}, "handover order m: the tables carry volume orders >= m"},
      {"table_photons", T::kInt, "1048576", 1024, 1e9, {}, "photons per multiple-scattering table"},
      {"table_tolerance", T::kReal, "0.01", 1e-4, 0.5, {}, "table compression error per cell, relative"},
      {"ms_boundary",
       T::kChoice,
       "halfspace",
       0,
       0,
       {"none", "image", "halfspace"},
       "table lookups near the medium's boundary (ms_boundary.h): none (unbounded medium), image "
       "(extrapolated-boundary image, A from F_dr), halfspace (image, A = 1, times a traced half-space "
       "gain)"},
  };
}

TableOptions TableOptionsFor(const IntegratorEntry& entry, const IntegratorParams& params) {
  TableOptions options;
  options.point_tables = entry.uses_point_tables;
  options.segment_tables = entry.uses_segment_tables;
  options.min_order = params.Int("ms_order");
  options.photons = params.Int("table_photons");
  options.tolerance = params.Real("table_tolerance");
  options.halfspace_gains = params.Choice("ms_boundary") == "halfspace";
  options.gains_reflected = !entry.renders_boundary_reflections;
  // Not the render seed: a table is a property of the material (its
  // statistical error is in its header), so every seed of a study shares
  // one cached table instead of rebuilding it.
  options.seed = 1;
  return options;
}

std::vector<ParamSpec> CommonParams() {
  using T = ParamSpec::Type;
  return {
      {"min_order", T::kInt, "0", 0, 1e6, {}, "only paths with at least this many volume events contribute"},
      {"max_order",
       T::kInt,
       "-1",
       -1,
       1e6,
       {},
       "only paths with at most this many volume events contribute (-1: any)"},
  };
}

// The table. Add a job type here: name, summary, parameters, stages, tables, factory.
const std::vector<IntegratorEntry>& IntegratorTable() {
  static const std::vector<IntegratorEntry> table = [] {
    std::vector<IntegratorEntry> t;
    {
      IntegratorEntry e;
      e.name = "volpath";
      e.summary = "unbiased volumetric path tracer with next-event estimation and MIS (the reference)";
      e.params = VolPathIntegrator::Params();
      e.stages = {"gather"};
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        return std::unique_ptr<Integrator>(new VolPathIntegrator(s, r, p));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "lighttrace";
      e.summary = "particle tracing from the lights, connected to the camera and splatted";
      e.params = LightTraceIntegrator::Params();
      e.stages = {"light_pass", "finish_pass"};
      e.measures_flux = true;
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        return std::unique_ptr<Integrator>(new LightTraceIntegrator(s, r, p));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "bdpt";
      e.summary =
          "volumetric bidirectional path tracing with MIS over all strategies (reference behind glass)";
      e.params = BdptIntegrator::Params();
      e.stages = {"gather", "finish_pass"};
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        return std::unique_ptr<Integrator>(new BdptIntegrator(s, r, p));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "vrl";
      e.summary = "virtual ray lights (Novak et al. 2012): light-path segments gathered along camera rays";
      e.params = VrlIntegrator::Params();
      e.stages = {"light_pass", "gather"};
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        return std::unique_ptr<Integrator>(new VrlIntegrator(s, r, p));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "vrl_ms";
      e.summary = "VRL for orders < ms_order plus segment tables for the rest (PHYSICS.md); layer ms";
      e.params = VrlIntegrator::MsParams();
      e.stages = {"tables", "light_pass", "gather"};
      e.uses_ms_tables = true;
      e.uses_point_tables = false;  // k = 0 VRLs are segment sources
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        if (!r.tables)
          throw std::invalid_argument("vrl_ms needs the multiple-scattering tables (tables stage)");
        return std::unique_ptr<Integrator>(new VrlIntegrator(s, r, p, /*tables=*/true));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "upbp";
      e.summary =
          "unified points, beams and paths (Krivanek et al. 2014): BPT, surface photons, PP3D, PB2D, "
          "BB1D under one extended MIS";
      e.params = UpbpIntegrator::Params();
      e.stages = {"light_pass", "gather", "finish_pass"};
      e.extra_layers = UpbpIntegrator::DebugLayers();
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        return std::unique_ptr<Integrator>(new UpbpIntegrator(s, r, p));
      };
      t.push_back(std::move(e));
    }
    {
      IntegratorEntry e;
      e.name = "upbp_ms";
      e.summary =
          "UPBP for orders < ms_order plus point tables sourced at light paths' first medium events "
          "(PHYSICS.md); layer ms";
      e.params = UpbpIntegrator::MsParams();
      e.stages = {"tables", "light_pass", "gather", "finish_pass"};
      e.uses_ms_tables = true;
      e.uses_segment_tables = false;           // photon points are point sources
      e.renders_boundary_reflections = false;  // UPBP stops below m
      e.extra_layers = UpbpIntegrator::DebugLayers();
      e.factory = [](const Scene& s, const RenderSettings& r, const IntegratorParams& p) {
        if (!r.tables)
          throw std::invalid_argument("upbp_ms needs the multiple-scattering tables (tables stage)");
        return std::unique_ptr<Integrator>(new UpbpIntegrator(s, r, p, /*tables=*/true));
      };
      t.push_back(std::move(e));
    }
    for (auto& e : t) {
      auto common = CommonParams();
      if (e.uses_ms_tables) {
        const auto tables = TableParams();
        common.insert(common.end(), tables.begin(), tables.end());
      }
      e.params.insert(e.params.begin(), common.begin(), common.end());
      if (!e.measures_flux) {
        // A camera-side estimator would read a flux meter as an orthographic view.
        e.factory = [name = e.name, make = std::move(e.factory)](const Scene& s, const RenderSettings& r,
                                                                 const IntegratorParams& p) {
          if (s.camera.type == Camera::Type::kFluxMeter)
            throw std::invalid_argument(name + " cannot measure a flux_meter camera (scene " + s.file +
                                        "): only lighttrace splats into one");
          return make(s, r, p);
        };
      }
    }
    return t;
  }();
  return table;
}

const IntegratorEntry& FindIntegrator(const std::string& name) {
  std::string known;
  for (const auto& e : IntegratorTable()) {
    if (e.name == name) return e;
    known += (known.empty() ? "" : ", ") + e.name;
  }
  throw std::invalid_argument("unknown integrator \"" + name + "\"; known: " + known);
}

const nlohmann::json& IntegratorParams::At(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw std::logic_error("integrator parameter not declared: " + name);
  return it->second;
}
double IntegratorParams::Real(const std::string& name) const { return At(name).get<double>(); }
int IntegratorParams::Int(const std::string& name) const { return At(name).get<int>(); }
bool IntegratorParams::Bool(const std::string& name) const { return At(name).get<bool>(); }
const std::string& IntegratorParams::Choice(const std::string& name) const {
  return At(name).get_ref<const std::string&>();
}
nlohmann::json IntegratorParams::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : values_) j[k] = v;
  return j;
}

static std::string RangeText(const ParamSpec& s) {
  std::ostringstream os;
  switch (s.type) {
    case ParamSpec::Type::kInt:
      os << "an integer in [" << (long long)s.lo << ", " << (long long)s.hi << "]";
      break;
    case ParamSpec::Type::kReal:
      os << "a number in [" << s.lo << ", " << s.hi << "]";
      break;
    case ParamSpec::Type::kBool:
      os << "true or false";
      break;
    case ParamSpec::Type::kChoice:
      os << "one of";
      for (const auto& c : s.choices) os << " " << c;
      break;
  }
  return os.str();
}

static nlohmann::json ParseValue(const IntegratorEntry& entry, const ParamSpec& s, const std::string& text) {
  const std::string where = entry.name + " parameter " + s.name + "=" + text + ": expected " + RangeText(s);
  switch (s.type) {
    case ParamSpec::Type::kInt: {
      size_t used = 0;
      long long v = 0;
      try {
        v = std::stoll(text, &used);
      } catch (const std::exception&) {
        throw std::invalid_argument(where);
      }
      if (used != text.size() || v < s.lo || v > s.hi) throw std::invalid_argument(where);
      return int(v);
    }
    case ParamSpec::Type::kReal: {
      size_t used = 0;
      double v = 0;
      try {
        v = std::stod(text, &used);
      } catch (const std::exception&) {
        throw std::invalid_argument(where);
      }
      if (used != text.size() || !std::isfinite(v) || v < s.lo || v > s.hi)
        throw std::invalid_argument(where);
      return v;
    }
    case ParamSpec::Type::kBool:
      if (text == "true" || text == "1") return true;
      if (text == "false" || text == "0") return false;
      throw std::invalid_argument(where);
    case ParamSpec::Type::kChoice:
      for (const auto& c : s.choices)
        if (c == text) return text;
      throw std::invalid_argument(where);
  }
  throw std::invalid_argument(where);
}

IntegratorParams ResolveParams(const IntegratorEntry& entry,
                               const std::map<std::string, std::string>& overrides) {
  IntegratorParams params;
  for (const auto& s : entry.params) params.Set(s.name, ParseValue(entry, s, s.default_value));
  for (const auto& [key, text] : overrides) {
    const ParamSpec* spec = nullptr;
    std::string allowed;
    for (const auto& s : entry.params) {
      if (s.name == key) spec = &s;
      allowed += (allowed.empty() ? "" : ", ") + s.name;
    }
    if (!spec)
      throw std::invalid_argument("unknown parameter \"" + key + "\" for integrator " + entry.name +
                                  "; allowed: " + allowed);
    params.Set(key, ParseValue(entry, *spec, text));
  }
  const int lo = params.Int("min_order"), hi = params.Int("max_order");
  if (hi >= 0 && hi < lo)
    throw std::invalid_argument(entry.name + ": max_order (" + std::to_string(hi) + ") < min_order (" +
                                std::to_string(lo) + ")");
  return params;
}

std::string DescribeIntegrators() {
  std::ostringstream os;
  for (const auto& e : IntegratorTable()) {
    os << e.name << ": " << e.summary << "\n  stages:";
    for (const auto& s : e.stages) os << " " << s;
    os << (e.uses_ms_tables ? "  (uses multiple-scattering tables)" : "") << "\n";
    if (!e.extra_layers.empty()) {
      os << "  extra layers:";
      for (const auto& l : e.extra_layers) os << " " << l;
      os << "\n";
    }
    for (const auto& p : e.params)
      os << "  " << p.name << " = " << p.default_value << "  (" << RangeText(p) << ")  " << p.doc << "\n";
  }
  return os.str();
}

}  // namespace haze
