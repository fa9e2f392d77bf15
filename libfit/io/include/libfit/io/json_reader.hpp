// Strict readers of JSON input files (scenarios, plan requests): typed fields
// with ranges, unknown keys rejected. Every error is an InputError naming the
// JSON pointer of the offending value and, with the located document
// (json_input.hpp), its line and column (else those of its nearest existing parent).
// Every JSON input is read through it, the same way.
#pragma once

#include <cstddef>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libfit/io/json_input.hpp"

namespace libfit::io {

// Reads and parses a JSON file (ReadJsonInput, ParseJsonLocated): defects are
// InputErrors with line and column; a file that cannot be read: "cannot open <what>".
LocatedJson ParseJsonFile(const std::string& path, const std::string& what = "file");

// One JSON object: read each field with the typed getters (absent fields keep
// the caller's default), then Done() rejects every key that was not asked for.
class JsonObjectReader {
 public:
  // ptr: JSON pointer of j ("" for the root); loc may be null (no source text).
  JsonObjectReader(const nlohmann::json& j, std::string ptr, const std::string& file, const LocatedJson* loc);

  [[noreturn]] void Fail(const std::string& ptr, const std::string& msg) const;
  std::string Key(const std::string& k) const { return ptr_ + "/" + k; }
  const std::string& ptr() const noexcept { return ptr_; }
  // The value of key k (marks it used), null if absent.
  const nlohmann::json* Get(const std::string& k);
  bool Has(const std::string& k) const { return j_.contains(k); }

  double NumOf(const nlohmann::json& v, const std::string& ptr, double lo, double hi) const;
  void Num(const std::string& k, double* out, double lo, double hi);
  void Int(const std::string& k, int* out, int lo, int hi);
  void Bool(const std::string& k, bool* out);
  void Str(const std::string& k, std::string* out);
  void Nums(const std::string& k, std::vector<double>* out, double lo, double hi, std::size_t min_n,
            std::size_t max_n = 100000);
  void Ints(const std::string& k, std::vector<int>* out, int lo, int hi, std::size_t min_n, std::size_t max_n = 100000);

  // Sub-object: f(JsonObjectReader&) if present, then its Done().
  template <class F>
  void Sub(const std::string& k, F f) {
    if (const nlohmann::json* v = Get(k)) {
      JsonObjectReader o(*v, Key(k), file_, loc_);
      f(o);
      o.Done();
    }
  }
  // Array of objects: f(JsonObjectReader&, index) per entry if present.
  template <class F>
  void Array(const std::string& k, F f, std::size_t min_n) {
    if (const nlohmann::json* v = Get(k)) {
      if (!v->is_array()) Fail(Key(k), "must be an array");
      if (v->size() < min_n) Fail(Key(k), "must have at least " + std::to_string(min_n) + " entries");
      for (std::size_t i = 0; i < v->size(); ++i) {
        JsonObjectReader o((*v)[i], Key(k) + "/" + std::to_string(i), file_, loc_);
        f(o, i);
        o.Done();
      }
    }
  }
  void Done() const;

 private:
  const nlohmann::json& j_;
  std::string ptr_;
  const std::string& file_;
  const LocatedJson* loc_;
  std::set<std::string> used_;
};

}  // namespace libfit::io
