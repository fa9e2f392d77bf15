#include "libfit/io/json_reader.hpp"
#include "libfit/io/json_input.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "libfit/io/error.hpp"

namespace libfit::io {

using nlohmann::json;

namespace {
std::string Fmt(double d) {
  std::ostringstream s;
  s << d;
  return s.str();
}
}  // namespace

LocatedJson ParseJsonFile(const std::string& path, const std::string& what) {
  return ParseJsonLocated(ReadJsonInput(path, what.c_str()), path);
}

JsonObjectReader::JsonObjectReader(const json& j, std::string ptr, const std::string& file, const LocatedJson* loc)
    : j_(j), ptr_(std::move(ptr)), file_(file), loc_(loc) {
  if (!j_.is_object()) Fail(ptr_, "must be an object");
}

void JsonObjectReader::Fail(const std::string& ptr, const std::string& msg) const {
  long line = 0, col = 0;
  if (loc_) loc_->LineColumn(SplitJsonPointer(ptr), &line, &col);
  throw InputError(file_, line, col, (ptr.empty() ? std::string("/") : ptr) + ": " + msg);
}

const json* JsonObjectReader::Get(const std::string& k) {
  used_.insert(k);
  auto it = j_.find(k);
  return it == j_.end() ? nullptr : &*it;
}

double JsonObjectReader::NumOf(const json& v, const std::string& ptr, double lo, double hi) const {
  if (!v.is_number()) Fail(ptr, "must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi) Fail(ptr, "must be in [" + Fmt(lo) + ", " + Fmt(hi) + "], got " + Fmt(d));
  return d;
}

void JsonObjectReader::Num(const std::string& k, double* out, double lo, double hi) {
  if (const json* v = Get(k)) *out = NumOf(*v, Key(k), lo, hi);
}

void JsonObjectReader::Int(const std::string& k, int* out, int lo, int hi) {
  if (const json* v = Get(k)) {
    if (!v->is_number_integer()) Fail(Key(k), "must be an integer");
    const long long i = v->get<long long>();
    if (i < lo || i > hi) Fail(Key(k), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    *out = static_cast<int>(i);
  }
}

void JsonObjectReader::Bool(const std::string& k, bool* out) {
  if (const json* v = Get(k)) {
    if (!v->is_boolean()) Fail(Key(k), "must be true or false");
    *out = v->get<bool>();
  }
}

void JsonObjectReader::Str(const std::string& k, std::string* out) {
  if (const json* v = Get(k)) {
    if (!v->is_string()) Fail(Key(k), "must be a string");
    *out = v->get<std::string>();
  }
}

void JsonObjectReader::Nums(const std::string& k, std::vector<double>* out, double lo, double hi, std::size_t min_n,
                            std::size_t max_n) {
  if (const json* v = Get(k)) {
    if (!v->is_array()) Fail(Key(k), "must be an array of numbers");
    if (v->size() < min_n || v->size() > max_n)
      Fail(Key(k), "must have " + std::to_string(min_n) + ".." + std::to_string(max_n) + " entries");
    out->clear();
    for (std::size_t i = 0; i < v->size(); ++i) out->push_back(NumOf((*v)[i], Key(k) + "/" + std::to_string(i), lo, hi));
  }
}

void JsonObjectReader::Ints(const std::string& k, std::vector<int>* out, int lo, int hi, std::size_t min_n,
                            std::size_t max_n) {
  if (const json* v = Get(k)) {
    if (!v->is_array()) Fail(Key(k), "must be an array of integers");
    if (v->size() < min_n || v->size() > max_n)
      Fail(Key(k), "must have " + std::to_string(min_n) + ".." + std::to_string(max_n) + " entries");
    out->clear();
    for (std::size_t i = 0; i < v->size(); ++i) {
      const json& e = (*v)[i];
      const std::string p = Key(k) + "/" + std::to_string(i);
      if (!e.is_number_integer()) Fail(p, "must be an integer");
      const long long n = e.get<long long>();
      if (n < lo || n > hi) Fail(p, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
      out->push_back(static_cast<int>(n));
    }
  }
}

void JsonObjectReader::Done() const {
  for (auto it = j_.begin(); it != j_.end(); ++it)
    if (!used_.count(it.key())) Fail(Key(it.key()), "unknown key");
}

}  // namespace libfit::io
