// A checked view of one JSON object: typed getters that name the file and
// the JSON pointer of a bad value, and a final check that reports every key
// nobody asked for (pbrt-v4's "unused parameter" rule), listing the allowed ones.
#pragma once

#include <initializer_list>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/math.h"
#include "engine/core/rgb.h"

namespace haze {

/// An input error: "<file>: <json pointer>: <what was expected>".
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& pointer, const std::string& what);
  const std::string& file() const { return file_; }
  const std::string& pointer() const { return pointer_; }

 private:
  std::string file_, pointer_;
};

/// Parses a JSON file; syntax errors name the file, line and column.
nlohmann::json ReadJsonFile(const std::string& path);

class ParamView {
 public:
  ParamView(const nlohmann::json& object, std::string file, std::string pointer);

  const std::string& file() const { return file_; }
  const std::string& pointer() const { return pointer_; }
  std::string PointerOf(const std::string& key) const { return pointer_ + "/" + key; }
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;

  bool Has(const std::string& key);
  double Number(const std::string& key);  // required
  double Number(const std::string& key, double fallback);
  double NonNegative(const std::string& key, double fallback);
  double Positive(const std::string& key);
  double Positive(const std::string& key, double fallback);
  int Integer(const std::string& key, int fallback, int lo, int hi);
  bool Bool(const std::string& key, bool fallback);
  std::string String(const std::string& key);  // required
  std::string String(const std::string& key, const std::string& fallback);
  /// A string that must be one of `allowed`.
  std::string Choice(const std::string& key, const std::vector<std::string>& allowed,
                     const std::string& fallback);
  std::string Choice(const std::string& key, const std::vector<std::string>& allowed);  // required
  Vec3 Vector(const std::string& key);                                                  // required [x, y, z]
  Vec3 Vector(const std::string& key, const Vec3& fallback);
  /// RGB from a number (gray) or [r, g, b]; every component finite and >= 0.
  RGB Color(const std::string& key);
  RGB Color(const std::string& key, const RGB& fallback);
  ParamView Object(const std::string& key);  // required object
  /// The raw value of a required key, for callers that check its form themselves.
  const nlohmann::json& Value(const std::string& key);
  /// A required array of objects.
  std::vector<ParamView> ObjectArray(const std::string& key);
  std::vector<ParamView> ObjectArray(const std::string& key, bool required);

  /// Throws for the first key that no getter asked for, listing the allowed keys.
  void CheckUnused() const;

 private:
  const nlohmann::json& Get(const std::string& key) const;
  double FiniteNumberAt(const nlohmann::json& v, const std::string& pointer) const;

  const nlohmann::json& object_;
  std::string file_, pointer_;
  std::set<std::string> queried_;
};

/// Human-readable JSON type name for messages.
std::string JsonTypeName(const nlohmann::json& v);

}  // namespace haze
