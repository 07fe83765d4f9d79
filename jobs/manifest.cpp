#include "jobs/manifest.h"

#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "engine/scene/scene.h"
#include "engine/util/json_params.h"
#include "integrators/registry.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr double kMaxBudgetSeconds = 1e6;  // about 11 days per job: anything larger is a typo
constexpr int kMaxBudgetPasses = 1000000000;
constexpr int kMaxSeeds = 1000;
constexpr size_t kMaxCheckpoints = 64;

std::string EscapedToken(const std::string& key) {  // RFC 6901
  std::string out;
  for (char c : key) out += c == '~' ? "~0" : (c == '/' ? "~1" : std::string(1, c));
  return out;
}

bool IsIdChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; }

std::string CheckedId(ParamView& v, const std::set<std::string>& taken) {
  const std::string id = v.String("id");
  if (id.empty() || !std::all_of(id.begin(), id.end(), IsIdChar))
    v.Fail("id", "expected a non-empty id of letters, digits, '_' and '-', got \"" + id + "\"");
  if (taken.count(id)) v.Fail("id", "duplicate id \"" + id + "\"");
  return id;
}

RenderBudget ParseBudget(ParamView v, bool* charge_tables = nullptr) {
  RenderBudget b;
  if (charge_tables) *charge_tables = v.Bool("charge_tables", false);
  const bool has_seconds = v.Has("seconds"), has_passes = v.Has("passes");
  if (has_seconds == has_passes) v.Fail("", "expected exactly one of \"seconds\" or \"passes\"");
  if (has_seconds) {
    b.seconds = v.Positive("seconds");
    if (b.seconds > kMaxBudgetSeconds)
      v.Fail("seconds", "expected at most " + std::to_string(int(kMaxBudgetSeconds)) +
                            " seconds per job, got " + json(b.seconds).dump());
  } else {
    b.passes = v.Integer("passes", 0, 1, kMaxBudgetPasses);
  }
  v.CheckUnused();
  return b;
}

template <typename T>
std::vector<T> AscendingPositiveList(ParamView& v, const std::string& key) {
  const json& a = v.Value(key);
  if (!a.is_array() || a.empty() || a.size() > kMaxCheckpoints)
    v.Fail(key,
           "expected an array of 1 to " + std::to_string(kMaxCheckpoints) + " ascending positive numbers");
  std::vector<T> out;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool ok = std::is_integral_v<T> ? a[i].is_number_integer() : a[i].is_number();
    if (!ok || a[i].get<double>() <= 0 || !std::isfinite(a[i].get<double>()) ||
        (!out.empty() && a[i].get<T>() <= out.back()))
      throw InputError(v.file(), v.PointerOf(key) + "/" + std::to_string(i),
                       std::string("expected ascending positive ") +
                           (std::is_integral_v<T> ? "integers" : "numbers") + ", got " + a[i].dump());
    out.push_back(a[i].get<T>());
  }
  return out;
}

CheckpointSchedule ParseCheckpoints(ParamView* v, const RenderBudget& budget) {
  CheckpointSchedule s;
  double first = budget.seconds > 0 ? budget.seconds / 64 : 1, factor = 2;
  if (v) {
    s.snapshots = v->Bool("snapshots", false);
    const int forms = int(v->Has("seconds")) + int(v->Has("passes")) + int(v->Has("geometric"));
    if (forms != 1) v->Fail("", "expected exactly one of \"seconds\", \"passes\" or \"geometric\"");
    if (v->Has("seconds")) s.seconds = AscendingPositiveList<double>(*v, "seconds");
    if (v->Has("passes")) s.passes = AscendingPositiveList<int64_t>(*v, "passes");
    if (v->Has("geometric")) {
      ParamView g = v->Object("geometric");
      first = g.Positive("first", first);
      factor = g.Positive("factor", factor);
      if (factor <= 1) g.Fail("factor", "expected a factor > 1");
      g.CheckUnused();
    }
    v->CheckUnused();
    if (!s.seconds.empty() || !s.passes.empty()) return s;
  }
  // Geometric in the budget's unit, up to the budget; the final image is always measured too.
  const double end = budget.seconds > 0 ? budget.seconds : double(budget.passes);
  for (double t = first; t < end && s.seconds.size() + s.passes.size() < kMaxCheckpoints; t *= factor) {
    if (budget.seconds > 0) {
      s.seconds.push_back(t);
    } else if (s.passes.empty() || int64_t(std::ceil(t)) > s.passes.back()) {
      s.passes.push_back(int64_t(std::ceil(t)));
    }
  }
  return s;
}

SweepAxis ParseAxis(const std::string& key, const json& spec, const std::string& file,
                    const std::string& where) {
  SweepAxis axis;
  if (key.rfind("scene:", 0) == 0) {
    axis.target = SweepAxis::Target::kScene;
    axis.key = key.substr(6);
    if (axis.key.empty() || axis.key[0] != '/')
      throw InputError(file, where,
                       "expected a JSON pointer after \"scene:\", e.g. \"scene:/media/0/albedo\"");
    axis.name = axis.key.substr(axis.key.rfind('/') + 1);
  } else if (key.rfind("param:", 0) == 0) {
    axis.target = SweepAxis::Target::kParam;
    axis.key = key.substr(6);
    axis.name = axis.key;
  } else {
    throw InputError(file, where,
                     "expected an axis key \"scene:/json/pointer\" or \"param:name\", got \"" + key + "\"");
  }
  const json* values = &spec;
  if (spec.is_object()) {
    ParamView v(spec, file, where);
    axis.name = v.String("name", axis.name);
    values = &v.Value("values");
    v.CheckUnused();
  }
  if (!values->is_array() || values->empty())
    throw InputError(file, where,
                     "expected a non-empty array of values (or {\"name\": ..., \"values\": [...]})");
  for (const json& x : *values) {
    if (x.is_object() || x.is_null())
      throw InputError(file, where, "expected sweep values, got " + JsonTypeName(x));
    axis.values.push_back(x);
  }
  if (axis.name.empty() || !std::all_of(axis.name.begin(), axis.name.end(), IsIdChar))
    throw InputError(file, where, "axis name \"" + axis.name + "\" must be letters, digits, '_' or '-'");
  return axis;
}

std::vector<SweepBlock> ParseSweeps(ParamView& root) {
  std::vector<SweepBlock> blocks;
  std::set<std::string> names;
  for (ParamView& b : root.ObjectArray("sweeps", false)) {
    SweepBlock block;
    block.zip = b.Bool("zip", false);
    const ParamView axes = b.Object("axes");  // checks that it is an object
    const json& a = b.Value("axes");
    if (a.empty()) b.Fail("axes", "expected at least one axis");
    for (auto it = a.begin(); it != a.end(); ++it) {
      const std::string where = axes.PointerOf(EscapedToken(it.key()));
      SweepAxis axis = ParseAxis(it.key(), it.value(), root.file(), where);
      if (!names.insert(axis.name).second)
        throw InputError(root.file(), where,
                         "two sweep axes are named \"" + axis.name + "\"; give one a {\"name\": ...}");
      if (block.zip && !block.axes.empty() && axis.values.size() != block.axes[0].values.size())
        throw InputError(root.file(), where,
                         "zipped axes need equal lengths: " + std::to_string(axis.values.size()) + " vs " +
                             std::to_string(block.axes[0].values.size()));
      block.axes.push_back(std::move(axis));
    }
    b.CheckUnused();
    blocks.push_back(std::move(block));
  }
  return blocks;
}

MetricSettings ParseMetrics(ParamView v) {
  MetricSettings m;
  if (v.Has("layers")) {
    const json& l = v.Value("layers");
    if (!l.is_array() || l.empty()) v.Fail("layers", "expected a non-empty array of layer names");
    for (const json& x : l) {
      if (!x.is_string()) v.Fail("layers", "expected layer names (strings), got " + JsonTypeName(x));
      m.layers.push_back(x.get<std::string>());
    }
  }
  m.mask = v.Choice("mask", {"all", "medium"}, m.mask);
  m.epsilon = v.Positive("epsilon", m.epsilon);
  m.firefly_k = v.Positive("firefly_k", m.firefly_k);
  if (v.Has("thresholds")) {
    const json& t = v.Value("thresholds");
    if (!t.is_array() || t.empty() || t.size() > 16)
      v.Fail("thresholds", "expected an array of 1 to 16 relMSE levels");
    m.thresholds.clear();
    for (size_t i = 0; i < t.size(); ++i) {
      if (!t[i].is_number() || !(t[i].get<double>() > 0) || !std::isfinite(t[i].get<double>()) ||
          std::count(m.thresholds.begin(), m.thresholds.end(), t[i].get<double>()))
        throw InputError(v.file(), v.PointerOf("thresholds") + "/" + std::to_string(i),
                         "expected distinct positive relMSE levels, got " + t[i].dump());
      m.thresholds.push_back(t[i].get<double>());
    }
    std::sort(m.thresholds.rbegin(), m.thresholds.rend());  // loosest first
  }
  v.CheckUnused();
  return m;
}

// Every point of one block, as axis name -> value.
std::vector<SweepPoint> BlockPoints(const SweepBlock& block) {
  std::vector<SweepPoint> points{{}};
  if (block.zip) {
    points.assign(block.axes[0].values.size(), {});
    for (const SweepAxis& a : block.axes)
      for (size_t i = 0; i < a.values.size(); ++i) points[i][a.name] = a.values[i];
    return points;
  }
  for (const SweepAxis& a : block.axes) {
    std::vector<SweepPoint> next;
    for (const SweepPoint& p : points)
      for (const json& v : a.values) {
        SweepPoint q = p;
        q[a.name] = v;
        next.push_back(std::move(q));
      }
    points = std::move(next);
  }
  return points;
}

std::string SanitizedIdPart(const std::string& text) {
  std::string out;
  for (char c : text) out += (IsIdChar(c) || c == '.' || c == '+') ? c : '_';
  return out;
}

std::vector<std::string> SplitPointer(const std::string& pointer) {
  std::vector<std::string> tokens;
  size_t i = 1;
  while (i <= pointer.size()) {
    const size_t j = std::min(pointer.find('/', i), pointer.size());
    std::string t = pointer.substr(i, j - i), u;
    for (size_t k = 0; k < t.size(); ++k) {  // RFC 6901 unescaping
      if (t[k] == '~' && k + 1 < t.size() && (t[k + 1] == '0' || t[k + 1] == '1')) {
        u += t[k + 1] == '0' ? '~' : '/';
        ++k;
      } else {
        u += t[k];
      }
    }
    tokens.push_back(u);
    i = j + 1;
  }
  return tokens;
}

bool ReadColor(const json& v, double out[3]) {
  if (v.is_number()) {
    out[0] = out[1] = out[2] = v.get<double>();
    return true;
  }
  if (!v.is_array() || v.size() != 3) return false;
  for (int c = 0; c < 3; ++c) {
    if (!v[size_t(c)].is_number()) return false;
    out[c] = v[size_t(c)].get<double>();
  }
  return true;
}

json ColorJson(const double c[3]) {
  if (c[0] == c[1] && c[1] == c[2]) return c[0];
  return json::array({c[0], c[1], c[2]});
}

// sigma_a/sigma_s(/scale) -> sigma_t/albedo, the same medium.
void ConvertMediumToAlbedoForm(json& medium) {
  if (!medium.contains("sigma_a") || !medium.contains("sigma_s")) return;
  double sa[3], ss[3], st[3], albedo[3];
  if (!ReadColor(medium["sigma_a"], sa) || !ReadColor(medium["sigma_s"], ss)) return;
  const double scale =
      medium.contains("scale") && medium["scale"].is_number() ? medium["scale"].get<double>() : 1;
  for (int c = 0; c < 3; ++c) {
    st[c] = scale * (sa[c] + ss[c]);
    albedo[c] = sa[c] + ss[c] > 0 ? ss[c] / (sa[c] + ss[c]) : 0;
  }
  medium.erase("sigma_a");
  medium.erase("sigma_s");
  medium.erase("scale");
  medium["sigma_t"] = ColorJson(st);
  medium["albedo"] = ColorJson(albedo);
}

}  // namespace

std::string ValueText(const json& value) {
  return value.is_string() ? value.get<std::string>() : value.dump();
}

void ApplySceneOverride(json& scene, const std::string& pointer, const json& value, const std::string& file,
                        const std::string& where) {
  if (pointer.empty() || pointer[0] != '/')
    throw InputError(file, where, "expected a JSON pointer starting with '/', got \"" + pointer + "\"");
  const std::vector<std::string> tokens = SplitPointer(pointer);
  json* node = &scene;
  std::string walked;
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::string& t = tokens[i];
    const bool last = i + 1 == tokens.size();
    if (node->is_array()) {
      json* found = nullptr;
      const bool numeric = !t.empty() && std::all_of(t.begin(), t.end(), ::isdigit);
      if (numeric && std::stoul(t) < node->size()) found = &(*node)[std::stoul(t)];
      for (json& e : *node)
        if (!found && e.is_object() && e.value("name", "") == t) found = &e;
      if (!found)
        throw InputError(file, where, "the scene has no element \"" + t + "\" (index or name) at " + walked);
      node = found;
    } else if (node->is_object()) {
      if (last) {
        if (walked.rfind("/media/", 0) == 0 && tokens.size() == 3 && (t == "albedo" || t == "sigma_t"))
          ConvertMediumToAlbedoForm(*node);
        (*node)[t] = value;
        return;
      }
      if (!node->contains(t))
        throw InputError(file, where, "the scene has no \"" + t + "\" at " + walked + "/");
      node = &(*node)[t];
    } else {
      throw InputError(file, where, "cannot descend into " + JsonTypeName(*node) + " at " + walked);
    }
    walked += "/" + t;
  }
  *node = value;  // the pointer named an array element
}

Manifest LoadManifest(const std::string& path) {
  Manifest m;
  m.file = path;
  m.json = ReadJsonFile(path);
  ParamView root(m.json, path, "");
  root.String("$schema", "");
  m.name = root.String("name", fs::path(path).stem().string());
  m.description = root.String("description", "");
  const fs::path base = fs::absolute(path).parent_path();

  std::set<std::string> ids;
  for (ParamView& s : root.ObjectArray("scenes")) {
    ManifestScene scene;
    scene.id = CheckedId(s, ids);
    ids.insert(scene.id);
    scene.file = (base / s.String("file")).lexically_normal().string();
    scene.overrides = s.Has("overrides") ? s.Value("overrides") : json::object();
    if (!scene.overrides.is_object())
      s.Fail("overrides",
             "expected an object {\"/json/pointer\": value}, got " + JsonTypeName(scene.overrides));
    s.CheckUnused();
    m.scenes.push_back(std::move(scene));
  }
  if (m.scenes.empty()) root.Fail("scenes", "expected at least one scene");

  ids.clear();
  for (ParamView& v : root.ObjectArray("methods")) {
    ManifestMethod method;
    method.id = CheckedId(v, ids);
    ids.insert(method.id);
    method.integrator = v.String("integrator");
    try {
      FindIntegrator(method.integrator);
    } catch (const std::invalid_argument& e) {
      v.Fail("integrator", e.what());
    }
    method.params = v.Has("params") ? v.Value("params") : json::object();
    if (!method.params.is_object()) v.Fail("params", "expected an object {\"name\": value}");
    v.CheckUnused();
    m.methods.push_back(std::move(method));
  }
  if (m.methods.empty()) root.Fail("methods", "expected at least one method");

  m.budget = ParseBudget(root.Object("budget"), &m.charge_tables);
  if (m.charge_tables && m.budget.seconds <= 0)
    root.Fail("budget", "\"charge_tables\" needs a time budget (\"seconds\")");
  if (root.Has("checkpoints")) {
    ParamView c = root.Object("checkpoints");
    m.checkpoints = ParseCheckpoints(&c, m.budget);
  } else {
    m.checkpoints = ParseCheckpoints(nullptr, m.budget);
  }

  if (root.Has("seeds")) {
    const json& s = root.Value("seeds");
    if (s.is_number_integer()) {
      const int n = root.Integer("seeds", 1, 1, kMaxSeeds);
      for (int i = 1; i <= n; ++i) m.seeds.push_back(uint64_t(i));
    } else if (s.is_array() && !s.empty() && s.size() <= size_t(kMaxSeeds)) {
      for (size_t i = 0; i < s.size(); ++i) {
        if (!s[i].is_number_unsigned() || std::count(m.seeds.begin(), m.seeds.end(), s[i].get<uint64_t>()))
          throw InputError(path, "/seeds/" + std::to_string(i),
                           "expected distinct non-negative integer seeds");
        m.seeds.push_back(s[i].get<uint64_t>());
      }
    } else {
      root.Fail("seeds", "expected a count (1.." + std::to_string(kMaxSeeds) + ") or an array of seeds");
    }
  } else {
    m.seeds = {1};
  }

  m.sweeps = ParseSweeps(root);
  for (size_t b = 0; b < m.sweeps.size(); ++b)
    for (const SweepAxis& a : m.sweeps[b].axes) {
      if (a.target != SweepAxis::Target::kParam) continue;
      bool used = false;
      for (const ManifestMethod& method : m.methods)
        for (const ParamSpec& p : FindIntegrator(method.integrator).params) used |= p.name == a.key;
      if (!used)
        throw InputError(path, "/sweeps/" + std::to_string(b) + "/axes",
                         "no method has the parameter \"" + a.key + "\" (see `haze list`)");
    }

  if (root.Has("reference")) {
    ParamView r = root.Object("reference");
    m.reference.integrator = r.String("integrator", m.reference.integrator);
    try {
      FindIntegrator(m.reference.integrator);
    } catch (const std::invalid_argument& e) {
      r.Fail("integrator", e.what());
    }
    if (r.Has("params")) m.reference.params = r.Value("params");
    if (!m.reference.params.is_object()) r.Fail("params", "expected an object {\"name\": value}");
    m.reference.budget = ParseBudget(r.Object("budget"));
    m.reference.seed = uint64_t(r.Integer("seed", int(m.reference.seed), 0, 2147483647));
    r.CheckUnused();
  } else {
    m.reference.budget.passes = 1024;
  }
  if (root.Has("metrics")) m.metrics = ParseMetrics(root.Object("metrics"));
  m.order_layers = root.Integer("order_layers", m.order_layers, 1, 64);
  root.CheckUnused();
  return m;
}

std::vector<ExperimentJob> ExpandManifest(const Manifest& m, const std::string& only) {
  auto params_text = [&](const json& params, const std::string& where, const IntegratorEntry& entry) {
    std::map<std::string, std::string> text;
    for (auto it = params.begin(); it != params.end(); ++it) {
      if (it->is_object() || it->is_array() || it->is_null())
        throw InputError(m.file, where + "/" + it.key(), "expected a number, string or boolean");
      text[it.key()] = ValueText(*it);
    }
    try {
      ResolveParams(entry, text);
    } catch (const std::invalid_argument& e) {
      throw InputError(m.file, where, e.what());
    }
    return text;
  };
  params_text(m.reference.params, "/reference/params", FindIntegrator(m.reference.integrator));

  std::vector<ExperimentJob> jobs;
  std::set<std::string> ids;
  for (size_t si = 0; si < m.scenes.size(); ++si) {
    const ManifestScene& scene = m.scenes[si];
    json base = ReadJsonFile(scene.file);
    for (auto it = scene.overrides.begin(); it != scene.overrides.end(); ++it)
      ApplySceneOverride(base, it.key(), it.value(), m.file, "/scenes/" + std::to_string(si) + "/overrides");

    // Each (scene, method) pair sees the sweep points restricted to the axes
    // that apply to it (scene axes always, parameter axes when its integrator
    // has the parameter), deduplicated, so zipped axes stay together.
    std::vector<std::vector<SweepPoint>> method_points(m.methods.size());
    std::vector<SweepPoint> scene_points;
    std::set<std::string> seen_scene_points;
    for (size_t mi = 0; mi < m.methods.size(); ++mi) {
      const IntegratorEntry& entry = FindIntegrator(m.methods[mi].integrator);
      std::vector<SweepPoint> points{{}};
      for (const SweepBlock& block : m.sweeps) {
        std::vector<SweepPoint> restricted;
        std::set<std::string> seen;
        for (const SweepPoint& p : BlockPoints(block)) {
          SweepPoint r;
          for (const SweepAxis& a : block.axes) {
            bool applies = a.target == SweepAxis::Target::kScene;
            for (const ParamSpec& spec : entry.params) applies |= spec.name == a.key;
            if (applies) r[a.name] = p.at(a.name);
          }
          if (seen.insert(json(r).dump()).second) restricted.push_back(std::move(r));
        }
        std::vector<SweepPoint> next;
        for (const SweepPoint& p : points)
          for (const SweepPoint& q : restricted) {
            SweepPoint u = p;
            u.insert(q.begin(), q.end());
            next.push_back(std::move(u));
          }
        points = std::move(next);
      }
      for (const SweepPoint& p : points) {
        SweepPoint scene_part;
        for (const SweepBlock& block : m.sweeps)
          for (const SweepAxis& a : block.axes)
            if (a.target == SweepAxis::Target::kScene) scene_part[a.name] = p.at(a.name);
        if (seen_scene_points.insert(json(scene_part).dump()).second) scene_points.push_back(scene_part);
      }
      method_points[mi] = std::move(points);
    }

    for (const SweepPoint& sp : scene_points) {
      json scene_json = base;
      for (size_t b = 0; b < m.sweeps.size(); ++b)
        for (const SweepAxis& a : m.sweeps[b].axes)
          if (a.target == SweepAxis::Target::kScene)
            ApplySceneOverride(scene_json, a.key, sp.at(a.name), m.file,
                               "/sweeps/" + std::to_string(b) + "/axes");
      try {
        ParseScene(scene_json, scene.file, fs::path(scene.file).parent_path().string());
      } catch (const std::exception& e) {
        std::string at;
        for (const auto& [k, v] : sp) at += " " + k + "=" + ValueText(v);
        throw InputError(m.file, "/scenes/" + std::to_string(si),
                         "scene \"" + scene.id + "\" with its overrides" +
                             (at.empty() ? "" : " and sweep" + at) + " is invalid: " + e.what());
      }
      for (size_t mi = 0; mi < m.methods.size(); ++mi) {
        const ManifestMethod& method = m.methods[mi];
        const IntegratorEntry& entry = FindIntegrator(method.integrator);
        for (const SweepPoint& p : method_points[mi]) {
          SweepPoint scene_part, method_part;
          for (const SweepBlock& block : m.sweeps)
            for (const SweepAxis& a : block.axes) {
              if (!p.count(a.name)) continue;
              (a.target == SweepAxis::Target::kScene ? scene_part : method_part)[a.name] = p.at(a.name);
            }
          if (scene_part != sp) continue;
          json params = method.params;
          for (const SweepBlock& block : m.sweeps)
            for (const SweepAxis& a : block.axes)
              if (method_part.count(a.name)) params[a.key] = method_part.at(a.name);
          const auto text = params_text(params, "/methods/" + std::to_string(mi) + "/params", entry);
          for (uint64_t seed : m.seeds) {
            ExperimentJob job;
            job.id = scene.id + "." + method.id;
            for (const auto& [k, v] : p) job.id += "." + k + "=" + SanitizedIdPart(ValueText(v));
            job.id += ".s" + std::to_string(seed);
            if (!ids.insert(job.id).second)
              throw InputError(m.file, "/sweeps",
                               "two jobs would share the id " + job.id +
                                   " (sweep values that differ only in punctuation?)");
            if (!only.empty() && fnmatch(only.c_str(), job.id.c_str(), 0) != 0) continue;
            job.scene = &scene;
            job.method = &method;
            job.seed = seed;
            job.scene_sweep = scene_part;
            job.method_sweep = method_part;
            job.scene_json = scene_json;
            job.scene_base_dir = fs::path(scene.file).parent_path().string();
            job.params = text;
            job.params_json = params;
            jobs.push_back(std::move(job));
          }
        }
      }
    }
  }
  return jobs;
}

}  // namespace haze
