#include "engine/util/json_params.h"

#include <fstream>
#include <sstream>

namespace haze {

namespace {

// nlohmann refuses a number literal that overflows a double (1e999) with
// out_of_range 406 rather than a parse_error, and the DOM parser reports
// no position for it. Re-parse with SAX, tracking the JSON pointer of the
// value being read, to say where the bad number is.
class OverflowLocator : public nlohmann::json_sax<nlohmann::json> {
 public:
  std::string pointer;  // of the offending value, once parse_error was called
  std::string token;    // the offending number as written
  size_t byte = 0;      // where it starts

  bool null() override { return Value(); }
  bool boolean(bool) override { return Value(); }
  bool number_integer(number_integer_t) override { return Value(); }
  bool number_unsigned(number_unsigned_t) override { return Value(); }
  bool number_float(number_float_t, const string_t&) override { return Value(); }
  bool string(string_t&) override { return Value(); }
  bool binary(binary_t&) override { return Value(); }
  bool start_object(size_t) override { return Push(false); }
  bool key(string_t& k) override {
    stack_.back().key = k;
    return true;
  }
  bool end_object() override { return Pop(); }
  bool start_array(size_t) override { return Push(true); }
  bool end_array() override { return Pop(); }
  bool parse_error(size_t position, const std::string& last_token,
                   const nlohmann::detail::exception&) override {
    for (const Frame& f : stack_) {
      const std::string part = f.array ? std::to_string(f.next) : f.key;
      std::string escaped;  // RFC 6901: "~" -> "~0", "/" -> "~1"
      for (char ch : part) escaped += ch == '~' ? "~0" : (ch == '/' ? "~1" : std::string(1, ch));
      pointer += "/" + escaped;
    }
    token = last_token;
    byte = position >= last_token.size() ? position - last_token.size() : 0;  // position is past the token
    return false;
  }

 private:
  struct Frame {
    bool array = false;
    size_t next = 0;  // arrays: index of the value being read
    std::string key;  // objects: key of the value being read
  };
  bool Value() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().next;
    return true;
  }
  bool Push(bool array) {
    stack_.push_back({array, 0, ""});
    return true;
  }
  bool Pop() {
    stack_.pop_back();
    return Value();
  }
  std::vector<Frame> stack_;
};

[[noreturn]] void ThrowOverflow(const std::string& path, const std::string& text) {
  OverflowLocator locator;
  nlohmann::json::sax_parse(text, &locator, nlohmann::json::input_format_t::json, false);
  size_t line = 1, col = 1;
  for (size_t i = 0; i < locator.byte && i < text.size(); ++i) {
    col = text[i] == '\n' ? 1 : col + 1;
    if (text[i] == '\n') ++line;
  }
  throw InputError(path, locator.pointer,
                   "expected a finite number, got " + locator.token + " (overflows a double; line " +
                       std::to_string(line) + ", column " + std::to_string(col) + ")");
}

}  // namespace

InputError::InputError(const std::string& file, const std::string& pointer, const std::string& what)
    : std::runtime_error(file + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + what),
      file_(file),
      pointer_(pointer) {}

nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::out_of_range&) {
    ThrowOverflow(path, ss.str());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the offset of the error: turn it into line and column.
    const std::string text = ss.str();
    size_t line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw InputError(
        path, "",
        "invalid JSON at line " + std::to_string(line) + ", column " + std::to_string(col) + ": " + e.what());
  }
}

std::string JsonTypeName(const nlohmann::json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

ParamView::ParamView(const nlohmann::json& object, std::string file, std::string pointer)
    : object_(object), file_(std::move(file)), pointer_(std::move(pointer)) {
  if (!object_.is_object())
    throw InputError(file_, pointer_, "expected an object, got " + JsonTypeName(object_));
}

void ParamView::Fail(const std::string& key, const std::string& what) const {
  throw InputError(file_, key.empty() ? pointer_ : PointerOf(key), what);
}

bool ParamView::Has(const std::string& key) {
  queried_.insert(key);
  return object_.contains(key);
}

const nlohmann::json& ParamView::Get(const std::string& key) const {
  auto it = object_.find(key);
  if (it == object_.end()) Fail(key, "required key is missing");
  return *it;
}

double ParamView::FiniteNumberAt(const nlohmann::json& v, const std::string& pointer) const {
  if (!v.is_number()) throw InputError(file_, pointer, "expected a number, got " + JsonTypeName(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InputError(file_, pointer, "expected a finite number");
  return d;
}

double ParamView::Number(const std::string& key) {
  queried_.insert(key);
  return FiniteNumberAt(Get(key), PointerOf(key));
}

double ParamView::Number(const std::string& key, double fallback) {
  return Has(key) ? Number(key) : fallback;
}

double ParamView::NonNegative(const std::string& key, double fallback) {
  const double v = Number(key, fallback);
  if (v < 0) Fail(key, "expected a number >= 0, got " + std::to_string(v));
  return v;
}

double ParamView::Positive(const std::string& key) {
  const double v = Number(key);
  if (!(v > 0)) Fail(key, "expected a number > 0, got " + std::to_string(v));
  return v;
}

double ParamView::Positive(const std::string& key, double fallback) {
  return Has(key) ? Positive(key) : fallback;
}

int ParamView::Integer(const std::string& key, int fallback, int lo, int hi) {
  if (!Has(key)) return fallback;
  const nlohmann::json& v = Get(key);
  if (!v.is_number_integer())
    Fail(key, "expected an integer, got " + (v.is_number() ? v.dump() : JsonTypeName(v)));
  const long long i = v.get<long long>();
  if (i < lo || i > hi)
    Fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                  std::to_string(i));
  return int(i);
}

bool ParamView::Bool(const std::string& key, bool fallback) {
  if (!Has(key)) return fallback;
  const nlohmann::json& v = Get(key);
  if (!v.is_boolean()) Fail(key, "expected true or false, got " + JsonTypeName(v));
  return v.get<bool>();
}

std::string ParamView::String(const std::string& key) {
  queried_.insert(key);
  const nlohmann::json& v = Get(key);
  if (!v.is_string()) Fail(key, "expected a string, got " + JsonTypeName(v));
  return v.get<std::string>();
}

std::string ParamView::String(const std::string& key, const std::string& fallback) {
  return Has(key) ? String(key) : fallback;
}

static std::string JoinQuoted(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", \"" : "\"") + names[i] + "\"";
  return out;
}

std::string ParamView::Choice(const std::string& key, const std::vector<std::string>& allowed) {
  const std::string v = String(key);
  for (const auto& a : allowed)
    if (a == v) return v;
  Fail(key, "unknown value \"" + v + "\"; expected one of " + JoinQuoted(allowed));
}

std::string ParamView::Choice(const std::string& key, const std::vector<std::string>& allowed,
                              const std::string& fallback) {
  return Has(key) ? Choice(key, allowed) : fallback;
}

Vec3 ParamView::Vector(const std::string& key) {
  queried_.insert(key);
  const nlohmann::json& v = Get(key);
  if (!v.is_array() || v.size() != 3)
    Fail(key, "expected an array of 3 numbers [x, y, z], got " + JsonTypeName(v));
  Vec3 out;
  for (int i = 0; i < 3; ++i) out[i] = FiniteNumberAt(v[size_t(i)], PointerOf(key) + "/" + std::to_string(i));
  return out;
}

Vec3 ParamView::Vector(const std::string& key, const Vec3& fallback) {
  return Has(key) ? Vector(key) : fallback;
}

RGB ParamView::Color(const std::string& key) {
  queried_.insert(key);
  const nlohmann::json& v = Get(key);
  RGB out;
  if (v.is_number()) {
    out = RGB(FiniteNumberAt(v, PointerOf(key)));
  } else if (v.is_array() && v.size() == 3) {
    for (int i = 0; i < 3; ++i)
      out[i] = FiniteNumberAt(v[size_t(i)], PointerOf(key) + "/" + std::to_string(i));
  } else {
    Fail(key, "expected a number or an array [r, g, b], got " + JsonTypeName(v));
  }
  for (int i = 0; i < 3; ++i)
    if (out[i] < 0) Fail(key, "expected non-negative values, got " + std::to_string(out[i]));
  return out;
}

RGB ParamView::Color(const std::string& key, const RGB& fallback) { return Has(key) ? Color(key) : fallback; }

ParamView ParamView::Object(const std::string& key) {
  queried_.insert(key);
  return ParamView(Get(key), file_, PointerOf(key));
}

const nlohmann::json& ParamView::Value(const std::string& key) {
  queried_.insert(key);
  return Get(key);
}

std::vector<ParamView> ParamView::ObjectArray(const std::string& key) { return ObjectArray(key, true); }

std::vector<ParamView> ParamView::ObjectArray(const std::string& key, bool required) {
  std::vector<ParamView> out;
  if (!Has(key)) {
    if (required) Fail(key, "required key is missing");
    return out;
  }
  const nlohmann::json& v = Get(key);
  if (!v.is_array()) Fail(key, "expected an array of objects, got " + JsonTypeName(v));
  for (size_t i = 0; i < v.size(); ++i)
    out.emplace_back(v[i], file_, PointerOf(key) + "/" + std::to_string(i));
  return out;
}

void ParamView::CheckUnused() const {
  for (auto it = object_.begin(); it != object_.end(); ++it) {
    if (queried_.count(it.key())) continue;
    std::vector<std::string> allowed(queried_.begin(), queried_.end());
    Fail(it.key(), "unknown key \"" + it.key() + "\"; allowed keys here: " + JoinQuoted(allowed));
  }
}

}  // namespace haze
