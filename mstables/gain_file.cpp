#include "mstables/gain_file.h"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/version.h"

namespace haze {
namespace {

using json = nlohmann::json;
constexpr const char* kFormat = "haze-halfspace-gain-1";

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// -0 and +0 define the same gain; only one may reach the key.
double Canonical(double v) { return v + 0.0; }

json DefinitionJson(const HalfspaceGainDefinition& d) {
  json j = {{"albedo", Canonical(d.albedo)},
            {"g", Canonical(d.g)},
            {"min_order", d.min_order},
            {"eta", Canonical(d.eta)},
            {"extent", Canonical(d.extent)},
            {"n_depth", d.n_depth},
            {"n_mu", d.n_mu},
            {"photons", d.photons},
            {"seed", d.seed}};
  // Only when set: the keys and files of the gains without it stay as they were.
  if (d.reflected) j["reflected"] = true;
  return j;
}

template <typename T>
T Field(const json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key)) Fail(path, std::string("malformed gain file: no \"") + key + "\"");
  // An integer field must hold an integer: a float out of range would make
  // the conversion undefined.
  if constexpr (std::is_same_v<T, bool>) {
    if (!j.at(key).is_boolean())
      Fail(path, std::string("malformed gain file: \"") + key + "\" is not a boolean");
  } else if constexpr (std::is_integral_v<T>) {
    if (!j.at(key).is_number_integer())
      Fail(path, std::string("malformed gain file: \"") + key + "\" is not an integer");
  }
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    Fail(path, std::string("malformed gain file: \"") + key + "\" has the wrong type");
  }
}

}  // namespace

std::string GainKey(const HalfspaceGainDefinition& def) {
  return Hex64(Xxh64(json{{"format", kFormat}, {"definition", DefinitionJson(def)}}.dump()));
}

void WriteGainFile(const std::string& path, const HalfspaceGain& gain) {
  json doc = {{"format", kFormat},
              {"haze_version", kVersion},
              {"definition", DefinitionJson(gain.definition())},
              {"relative_error", gain.relative_error()},
              {"seconds", gain.seconds()},
              {"gain", gain.values()}};
  doc["xxh64"] = Hex64(Xxh64(doc.dump()));
  WriteTextAtomically(path, doc.dump() + "\n");
}

HalfspaceGain ReadGainFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open gain file");
  std::stringstream text;
  text << in.rdbuf();
  json doc;
  try {
    doc = json::parse(text.str());
  } catch (const json::parse_error& e) {
    Fail(path, std::string("malformed gain file: not JSON: ") + e.what());
  }
  if (!doc.is_object()) Fail(path, "malformed gain file: not a JSON object");
  if (Field<std::string>(doc, "format", path) != kFormat)
    Fail(path, std::string("not a haze half-space gain file (expected format \"") + kFormat + "\")");
  const std::string stored = Field<std::string>(doc, "xxh64", path);
  doc.erase("xxh64");
  if (Hex64(Xxh64(doc.dump())) != stored) Fail(path, "checksum mismatch (damaged gain file)");
  const json& d = doc["definition"];
  HalfspaceGainDefinition def;
  def.albedo = Field<double>(d, "albedo", path);
  def.g = Field<double>(d, "g", path);
  def.min_order = Field<int>(d, "min_order", path);
  def.eta = Field<double>(d, "eta", path);
  def.extent = Field<double>(d, "extent", path);
  def.n_depth = Field<int>(d, "n_depth", path);
  def.n_mu = Field<int>(d, "n_mu", path);
  def.photons = Field<int64_t>(d, "photons", path);
  def.seed = Field<uint64_t>(d, "seed", path);
  def.reflected = d.contains("reflected") && Field<bool>(d, "reflected", path);
  try {
    return HalfspaceGain(def, Field<std::vector<float>>(doc, "gain", path),
                         Field<double>(doc, "relative_error", path), Field<double>(doc, "seconds", path));
  } catch (const std::invalid_argument& e) {
    Fail(path, std::string("malformed gain file: ") + e.what());
  }
}

}  // namespace haze
