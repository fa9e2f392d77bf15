// REPORT.json access, tables and sentence helpers of the HTML fit report.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "libfit/plot/number_format.hpp"
#include "report_html_parts.hpp"

namespace libfit::plot::report {
std::string E(std::string_view s) { return HtmlEscape(s); }

const json* Get(const json* o, const char* k) {
  return o && o->is_object() && o->contains(k) ? &o->at(k) : nullptr;
}
const json* Get(const json& o, const char* k) { return Get(&o, k); }
double Num(const json* o, const char* k) {
  const json* v = Get(o, k);
  return v && v->is_number() ? v->get<double>() : kNaN;
}
std::string Str(const json* o, const char* k) {
  const json* v = Get(o, k);
  return v && v->is_string() ? v->get<std::string>() : std::string();
}
long long Int(const json* o, const char* k, long long fallback) {
  const json* v = Get(o, k);
  return v && v->is_number() ? v->get<long long>() : fallback;
}
bool Bool(const json* o, const char* k) {
  const json* v = Get(o, k);
  return v && v->is_boolean() && v->get<bool>();
}

std::string Render(const HtmlTable& t) {
  auto cls = [&](std::size_t c) { return c < t.numeric.size() && t.numeric[c] ? " class=\"num\"" : ""; };
  std::string s = "<div class=\"table-wrap\"" + (t.id.empty() ? std::string() : " id=\"" + E(t.id) + "\"") + "><table>\n";
  if (!t.caption.empty()) s = "<div class=\"caption\">" + E(t.caption) + "</div>\n" + s;
  s += "<thead><tr>";
  for (std::size_t c = 0; c < t.header.size(); ++c) s += std::string("<th") + cls(c) + ">" + E(t.header[c]) + "</th>";
  s += "</tr></thead>\n<tbody>\n";
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const std::string rc = r < t.row_class.size() && !t.row_class[r].empty() ? " class=\"" + t.row_class[r] + "\"" : "";
    s += "<tr" + rc + ">";
    for (std::size_t c = 0; c < t.rows[r].size(); ++c) s += std::string("<td") + cls(c) + ">" + t.rows[r][c] + "</td>";
    s += "</tr>\n";
  }
  return s + "</tbody></table></div>\n";
}

// ---- Any JSON value as tables: never JSON text ------------------------------
// A cell holds a scalar, a list of scalars, or an object of scalars as
// "key value; ..."; anything deeper becomes its own table below (path as
// caption) down to kMaxDepth, then a pointer into REPORT.json.

constexpr int kMaxDepth = 1;

namespace {

bool AllScalar(const json& a) {
  for (const auto& e : a)
    if (e.is_structured()) return false;
  return true;
}

}  // namespace

bool Inline(const json& v) { return !v.is_structured() || (v.is_array() && AllScalar(v)) || (v.is_object() && AllScalar(v)); }

std::string InlineHtml(const json& v, const std::string& key) {
  if (v.is_object()) {
    if (v.empty()) return "-";
    std::string s;
    for (auto it = v.begin(); it != v.end(); ++it)
      s += (s.empty() ? "" : "; ") + E(it.key()) + " " + E(fmt::Json(it.value(), it.key()));
    return s;
  }
  if (v.is_array() && v.empty()) return "none";
  return E(fmt::Json(v, key));
}

namespace {

// A structured cell: a table below, or where REPORT.json has it.
std::string Deeper(std::vector<std::pair<std::string, const json*>>& below, const std::string& path, const json& v,
                   int depth) {
  const std::string n = std::to_string(v.size()) + (v.is_array() ? " rows" : " values");
  if (depth + 1 > kMaxDepth) return E(n + ", in REPORT.json at " + path);
  below.emplace_back(path, &v);
  return E(n + ", table " + path + " below");
}

}  // namespace

void Tables(std::string& h, const std::string& path, const json& v, int depth) {
  std::vector<std::pair<std::string, const json*>> below;
  HtmlTable t;
  t.caption = path;
  if (v.is_object()) {
    t.header = {"key", "value"};
    for (auto it = v.begin(); it != v.end(); ++it)
      t.rows.push_back({E(it.key()), Inline(it.value()) ? InlineHtml(it.value(), it.key())
                                                        : Deeper(below, path + "." + it.key(), it.value(), depth)});
  } else if (v.is_array() && !v.empty() && std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_array() && AllScalar(e); })) {
    std::size_t w = 0;
    for (const auto& e : v) w = std::max(w, e.size());
    t.header.push_back("row");
    for (std::size_t c = 0; c < w; ++c) t.header.push_back(std::to_string(c));
    t.numeric.assign(w + 1, true);
    for (std::size_t r = 0; r < v.size(); ++r) {
      std::vector<std::string> row{std::to_string(r)};
      for (const auto& e : v[r]) row.push_back(E(fmt::Json(e, path)));
      t.rows.push_back(std::move(row));
    }
  } else if (v.is_array()) {
    std::set<std::string> seen;
    for (const auto& e : v)
      if (e.is_object())
        for (auto it = e.begin(); it != e.end(); ++it)
          if (seen.insert(it.key()).second) t.header.push_back(it.key());
    if (t.header.empty()) t.header.push_back("value");
    t.numeric.assign(t.header.size(), true);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const json& e = v[i];
      std::vector<std::string> r;
      if (!e.is_object()) {
        r.push_back(Inline(e) ? InlineHtml(e, path) : Deeper(below, path + "[" + std::to_string(i) + "]", e, depth));
        r.resize(t.header.size());
        t.numeric[0] = t.numeric[0] && e.is_number();
      } else {
        for (std::size_t c = 0; c < t.header.size(); ++c) {
          const json* x = Get(e, t.header[c].c_str());
          if (x && !x->is_number() && !x->is_null()) t.numeric[c] = false;
          r.push_back(!x ? std::string()
                         : Inline(*x) ? InlineHtml(*x, t.header[c])
                                      : Deeper(below, path + "[" + std::to_string(i) + "]." + t.header[c], *x, depth));
        }
      }
      t.rows.push_back(std::move(r));
    }
  }
  h += Render(t);
  for (const auto& [p, x] : below) Tables(h, p, *x, depth + 1);
}

// ---- Sentences -------------------------------------------------------------

// `command` in a sentence (already escaped) as <code>.
std::string Code(const std::string& html) {
  std::string out;
  bool open = false;
  for (char c : html) {
    if (c == '`') {
      out += open ? "</code>" : "<code>";
      open = !open;
    } else {
      out += c;
    }
  }
  return open ? out + "</code>" : out;
}

std::string Plural(long long n, const char* one, const char* many) { return fmt::Count(n) + " " + (n == 1 ? one : many); }

std::string RmsWithSe(double rms, double se) {
  if (!std::isfinite(rms)) return "n/a";
  std::string s = fmt::MmUnit(rms);
  if (std::isfinite(se) && se > 0) s = fmt::Mm(rms) + " &plusmn; " + E(fmt::Se(se)) + " mm";
  return s;
}

}  // namespace libfit::plot::report
