// Tracker exports (tracker_export.hpp): the Leica and point-list header
// roles and row readers, the public entry points.
#include "libfit/io/tracker_export.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "libfit/io/error.hpp"
#include "libfit/io/time_stamp.hpp"
#include "libfit/io/sha256.hpp"
#include "tracker_export_internal.hpp"

namespace libfit::io {

using namespace export_text;  // tracker_export_internal.hpp

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class Role {
  kX, kY, kZ, kU, kUX, kUY, kUZ, kTilt, kQ, kImageRms, kTemp, kPressure, kHumidity,
  kTarget, kTime, kOtg, kDelete, kName, kGeneric
};

struct Column {
  Role role = Role::kGeneric;
  std::string source;    // header cell as written (trimmed)
  std::string channel;   // output channel name (numeric roles)
  double scale = 1.0;    // value * scale + offset
  double offset = 0.0;
  int q = 0;             // quaternion component
  long header_col = 1;
};

class ExportParser {
 public:
  ExportParser(const Table& t, ExportSummary* sum) : t_(t), sum_(sum) {}

  Log Run(ExportFormat f) {
    log_.path = t_.name;
    log_.metadata["source_format"] = ToString(f);
    if (f == ExportFormat::kLeica) LeicaHeader();
    else PointsHeader();
    Rows();
    return std::move(log_);
  }

 private:
  [[noreturn]] void Fail(long line, long col, const std::string& m) const { throw InputError(t_.name, line, col, m); }

  void Add(Column c) {
    const bool single = c.role == Role::kTime || c.role == Role::kOtg || c.role == Role::kTarget || c.role == Role::kName;
    for (const auto& o : cols_)
      if (single && o.role == c.role)
        Fail(header_line_, c.header_col, "column '" + c.source + "' repeats the role of '" + o.source + "'");
    for (const auto& o : cols_)
      if (!c.channel.empty() && o.channel == c.channel && o.role != Role::kDelete)
        Fail(header_line_, c.header_col,
             "column '" + c.source + "' gives channel " + c.channel + " again (first from '" + o.source + "')");
    cols_.push_back(std::move(c));
  }

  void LeicaHeader() {
    const Line& h = t_.lines.front();
    header_line_ = h.number;
    first_data_ = 1;
    for (const Cell& cell : h.cells) {
      const std::string src(Trim(cell.text));
      // Not a structured binding: the lambda below captures unit (clang 14
      // does not capture bindings).
      const auto name_unit = NameUnit(cell.text);
      const auto& nm = name_unit.first;
      const auto& unit = name_unit.second;
      const std::string key = Lower(nm);
      Column c;
      c.source = src;
      c.header_col = cell.col;
      auto length = [&](Role r, const std::string& ch, double factor) {
        const double s = LengthScale(unit);
        if (s == 0.0)
          Fail(h.number, cell.col, "column '" + src + "': unknown length unit '" + unit + "' (mm, m, in, um)");
        c.role = r;
        c.channel = ch;
        c.scale = s * factor;
      };
      if (src.empty() && &cell == &h.cells.back()) {
        c.role = Role::kDelete;  // trailing separator
      } else if (src.empty()) {
        Fail(h.number, cell.col, "empty column name");
      } else if (key == "x" || key == "y" || key == "z") {
        length(key == "x" ? Role::kX : key == "y" ? Role::kY : Role::kZ, std::string(1, static_cast<char>(std::toupper(key[0]))) + "_mm", 1.0);
      } else if (key == "u(95)") {
        length(Role::kU, kUncertaintyChannel, 0.5);
      } else if (key == "u(95) x" || key == "u(95) y" || key == "u(95) z") {
        const int a = key.back() - 'x';
        length(a == 0 ? Role::kUX : a == 1 ? Role::kUY : Role::kUZ, kAxisUncertaintyChannels[a], 0.5);
      } else if (key == "tilt") {
        const std::string u = Lower(unit);
        c.role = Role::kTilt;
        c.channel = "tilt_deg";
        if (u == "rad") c.scale = 180.0 / M_PI;
        else if (u != "deg" && u != "\xC2\xB0" && !u.empty())
          Fail(h.number, cell.col, "column '" + src + "': unknown angle unit '" + unit + "' (deg, rad)");
      } else if (key.size() == 2 && key[0] == 'q' && key[1] >= '0' && key[1] <= '3' && unit.empty()) {
        c.role = Role::kQ;
        c.q = key[1] - '0';
        c.channel = std::string("probe_q") + key[1];
      } else if (key == "image rms") {
        const double s = LengthScale(unit);
        if (s == 0.0) Fail(h.number, cell.col, "column '" + src + "': unknown length unit '" + unit + "'");
        c.role = Role::kImageRms;
        c.channel = "image_rms_um";
        c.scale = s * 1000.0;
      } else if (key == "temperature") {
        const std::string u = Token(unit);
        c.role = Role::kTemp;
        c.channel = "air_temp_C";
        if (u == "F") c.scale = 5.0 / 9.0, c.offset = -32.0 * 5.0 / 9.0;
        else if (u != "C")
          Fail(h.number, cell.col, "column '" + src + "': unknown temperature unit '" + unit + "' (C, F)");
      } else if (key == "pressure") {
        const std::string u = Lower(unit);
        c.role = Role::kPressure;
        if (u == "mbar" || u == "hpa") c.channel = "air_pressure_hPa";
        else c.channel = "air_pressure_" + Token(unit);
      } else if (key == "humidity") {
        c.role = Role::kHumidity;
        c.channel = unit == "%" || unit.empty() ? "air_humidity_pct" : "air_humidity_" + Token(unit);
      } else if (key == "target") {
        c.role = Role::kTarget;
      } else if (key == "time stamp" || key == "timestamp" || key == "time") {
        c.role = Role::kTime;
      } else if (key == "otg applied") {
        c.role = Role::kOtg;
      } else if (key == "delete") {
        c.role = Role::kDelete;
      } else {
        c.role = Role::kGeneric;
        const std::string base = Token(nm), u = Token(unit);
        if (base.empty()) Fail(h.number, cell.col, "column '" + src + "' has no usable name");
        c.channel = u.empty() ? base : base + "_" + u;
      }
      Add(std::move(c));
    }
    RequireXyz(h);
  }

  void RequireXyz(const Line& h) {
    for (Role r : {Role::kX, Role::kY, Role::kZ}) {
      bool found = false;
      for (const auto& c : cols_) found = found || c.role == r;
      if (!found) {
        const char* n = r == Role::kX ? "X" : r == Role::kY ? "Y" : "Z";
        Fail(h.number, 1, std::string("missing required column ") + n + " (the measured point: `" + n + "  [mm]`)");
      }
    }
  }

  static bool IsNumber(const std::string& s, char sep) {
    double v;
    return ParseNumber(s, sep, &v);
  }

  void PointsHeader() {
    const Line& h = t_.lines.front();
    const char sep = t_.sep;
    const bool headerless = h.cells.size() >= 4 && !IsNumber(h.cells[0].text, sep) && IsNumber(h.cells[1].text, sep) &&
                            IsNumber(h.cells[2].text, sep) && IsNumber(h.cells[3].text, sep);
    if (headerless) {
      header_line_ = 0;
      first_data_ = 0;
      if (h.cells.size() > 5)
        Fail(h.number, h.cells[5].col, "a point list without a header has name,X,Y,Z[,time]; this line has " +
                                           std::to_string(h.cells.size()) + " cells");
      const char* names[5] = {"name", "X", "Y", "Z", "time"};
      const Role roles[5] = {Role::kName, Role::kX, Role::kY, Role::kZ, Role::kTime};
      for (std::size_t k = 0; k < h.cells.size(); ++k) {
        Column c;
        c.role = roles[k];
        c.source = std::string(names[k]) + " (column " + std::to_string(k + 1) + ", no header; mm)";
        if (k >= 1 && k <= 3) c.channel = std::string(names[k]) + "_mm";
        cols_.push_back(c);
      }
      return;
    }
    header_line_ = h.number;
    first_data_ = 1;
    int x_index = -1;
    for (std::size_t k = 0; k < h.cells.size(); ++k) {
      const Cell& cell = h.cells[k];
      const std::string src(Trim(cell.text));
      Column c;
      c.source = src;
      c.header_col = cell.col;
      char axis = 0;
      double scale = 0;
      const std::string key = Lower(NameUnit(cell.text).first);
      if (src.empty() && k + 1 == h.cells.size()) {
        c.role = Role::kDelete;
      } else if (src.empty()) {
        Fail(h.number, cell.col, "empty column name");
      } else if (AxisName(cell.text, &axis, &scale)) {
        if (scale == 0.0) Fail(h.number, cell.col, "column '" + src + "': unknown length unit (mm, m, in, um)");
        c.role = axis == 'x' ? Role::kX : axis == 'y' ? Role::kY : Role::kZ;
        c.channel = std::string(1, static_cast<char>(std::toupper(axis))) + "_mm";
        c.scale = scale;
        if (axis == 'x') x_index = static_cast<int>(k);
      } else if (key == "time" || key == "t" || key == "t_s" || key == "timestamp" || key == "time stamp" ||
                 key == "date/time" || key == "date time" || key == "datetime") {
        c.role = Role::kTime;
      } else if (key == "name" || key == "point" || key == "point name" || key == "pointname" || key == "label" ||
                 key == "id") {
        c.role = Role::kName;
      } else {
        c.role = Role::kGeneric;
        auto [nm, unit] = NameUnit(cell.text);
        const std::string base = Token(nm), u = Token(unit);
        if (base.empty()) Fail(h.number, cell.col, "column '" + src + "' has no usable name");
        c.channel = u.empty() ? base : base + "_" + u;
      }
      Add(std::move(c));
    }
    RequireXyz(h);
    // Without a name-like header, the text column right before X names the points.
    bool named = false;
    for (const auto& c : cols_) named = named || c.role == Role::kName;
    if (!named && x_index > 0 && cols_[static_cast<std::size_t>(x_index - 1)].role == Role::kGeneric) {
      bool text = false;
      for (std::size_t r = first_data_; r < t_.lines.size() && !text; ++r) {
        const auto& cells = t_.lines[r].cells;
        if (static_cast<std::size_t>(x_index - 1) < cells.size())
          text = !IsNumber(cells[static_cast<std::size_t>(x_index - 1)].text, sep);
      }
      if (text) {
        cols_[static_cast<std::size_t>(x_index - 1)].role = Role::kName;
        cols_[static_cast<std::size_t>(x_index - 1)].channel.clear();
      }
    }
  }

  void Rows() {
    const std::size_t nc = cols_.size();
    const char sep = t_.sep;
    const std::size_t nrows = t_.lines.size() - first_data_;
    if (nrows == 0) Fail(header_line_, 1, "header only: no data rows");
    // Per column: cells of every row (validated below).
    std::vector<std::vector<const Cell*>> cells(nc);
    for (std::size_t r = first_data_; r < t_.lines.size(); ++r) {
      const Line& l = t_.lines[r];
      if (l.cells.size() != nc) {
        const long col = l.cells.size() > nc ? l.cells[nc].col : Chars(l.text) + 1;
        Fail(l.number, col, "row has " + std::to_string(l.cells.size()) + " fields, the header has " + std::to_string(nc));
      }
      for (std::size_t k = 0; k < nc; ++k) cells[k].push_back(&l.cells[k]);
    }
    auto line_of = [&](std::size_t r) { return t_.lines[first_data_ + r].number; };
    auto where = [&](std::size_t k) { return "column '" + cols_[k].source + "'"; };
    log_.line.resize(nrows);
    for (std::size_t r = 0; r < nrows; ++r) log_.line[r] = line_of(r);

    std::vector<double> xyz[3];
    for (auto& v : xyz) v.assign(nrows, kNaN);
    std::vector<double> t_s(nrows, 0.0);
    bool have_time = false;
    std::vector<std::string> names;
    for (std::size_t k = 0; k < nc; ++k) {
      const Column& c = cols_[k];
      const auto& col = cells[k];
      switch (c.role) {
        case Role::kX:
        case Role::kY:
        case Role::kZ: {
          const int a = c.role == Role::kX ? 0 : c.role == Role::kY ? 1 : 2;
          for (std::size_t r = 0; r < nrows; ++r) {
            if (Trim(col[r]->text).empty() || Lower(Trim(col[r]->text)) == "nan") continue;  // no measurement
            double v;
            if (!ParseNumber(col[r]->text, sep, &v))
              Fail(line_of(r), col[r]->col, BadNumber(col[r]->text) + where(k));
            xyz[a][r] = v * c.scale;
          }
          sum_->columns.push_back(c.source + " -> " + c.channel + (c.scale != 1.0 ? " (x " + Shortest(c.scale) + ")" : ""));
          break;
        }
        case Role::kU:
        case Role::kUX:
        case Role::kUY:
        case Role::kUZ: {
          // Standard uncertainty u = U(95) / 2; a printed 0 was rounded: half its last digit.
          std::vector<double> v(nrows);
          int dec = 0;
          for (std::size_t r = 0; r < nrows; ++r) {
            int d = 0;
            if (!ParseNumber(col[r]->text, sep, &v[r], &d))
              Fail(line_of(r), col[r]->col, BadNumber(col[r]->text) + where(k));
            if (v[r] < 0) Fail(line_of(r), col[r]->col, "negative uncertainty in " + where(k));
            dec = std::max(dec, d);
          }
          const double floor = 0.5 * std::pow(10.0, -dec);
          for (double& x : v) x = std::max(x, floor) * c.scale;
          log_.extra.push_back({c.channel, std::move(v)});
          sum_->columns.push_back(c.source + " -> " + c.channel + " (U(95) / 2, standard uncertainty)");
          break;
        }
        case Role::kTilt:
        case Role::kQ:
        case Role::kImageRms:
        case Role::kTemp:
        case Role::kPressure:
        case Role::kHumidity:
        case Role::kGeneric: {
          std::vector<double> v(nrows);
          bool numeric = true;
          for (std::size_t r = 0; r < nrows && numeric; ++r) {
            numeric = ParseNumber(col[r]->text, sep, &v[r]);
            if (!numeric && c.role != Role::kGeneric)
              Fail(line_of(r), col[r]->col, BadNumber(col[r]->text) + where(k));
            v[r] = v[r] * c.scale + c.offset;
          }
          if (numeric) {
            log_.extra.push_back({c.channel, std::move(v)});
            sum_->columns.push_back(c.source + " -> " + c.channel);
            break;
          }
          // A text column: kept as metadata when it holds one value.
          const std::string first(Trim(col[0]->text));
          for (std::size_t r = 1; r < nrows; ++r)
            if (std::string(Trim(col[r]->text)) != first)
              Fail(line_of(r), col[r]->col,
                   "column '" + c.source + "' holds text that changes ('" + first + "', then '" +
                       std::string(Trim(col[r]->text)) + "'): not a number, not one value for the whole export");
          MetaKey(c, first);
          sum_->columns.push_back(c.source + " -> metadata " + MetaName(c));
          break;
        }
        case Role::kTarget: {
          std::vector<std::string> seen;
          std::vector<double> id(nrows);
          for (std::size_t r = 0; r < nrows; ++r) {
            const std::string s(Trim(col[r]->text));
            auto it = std::find(seen.begin(), seen.end(), s);
            if (it == seen.end()) {
              seen.push_back(s);
              it = seen.end() - 1;
            }
            id[r] = static_cast<double>(it - seen.begin());
          }
          std::string joined;
          for (const auto& s : seen) joined += (joined.empty() ? "" : " | ") + s;
          log_.metadata["target"] = joined;
          if (seen.size() > 1) {
            log_.extra.push_back({"target_id", std::move(id)});
            sum_->columns.push_back(c.source + " -> metadata target, channel target_id (" + std::to_string(seen.size()) + " targets)");
          } else {
            sum_->columns.push_back(c.source + " -> metadata target");
          }
          break;
        }
        case Role::kTime: {
          have_time = true;
          // Seconds (all cells numbers) or absolute stamps.
          bool seconds = true;
          for (std::size_t r = 0; r < nrows && seconds; ++r) seconds = IsNumber(col[r]->text, sep);
          TimeStamp origin;
          for (std::size_t r = 0; r < nrows; ++r) {
            if (seconds) {
              ParseNumber(col[r]->text, sep, &t_s[r]);
            } else {
              TimeStamp ts;
              std::string err;
              if (!ParseTimeStamp(col[r]->text, &ts, &err))
                Fail(line_of(r), col[r]->col, "time stamp '" + std::string(Trim(col[r]->text)) + "' in " + where(k) + ": " + err);
              if (r == 0) origin = ts;
              if (!SecondsBetween(origin, ts, &t_s[r]))
                Fail(line_of(r), col[r]->col, "time stamp with a time zone mixed with stamps without one");
            }
            if (r > 0 && t_s[r] < t_s[r - 1])
              Fail(line_of(r), col[r]->col,
                   "time goes backwards: '" + std::string(Trim(col[r]->text)) + "' is before the previous row's '" +
                       std::string(Trim(col[r - 1]->text)) + "'" + (seconds ? "" : " (local time: a daylight-saving change?)"));
          }
          if (!seconds) {
            log_.metadata[kTimeOriginKey] = FormatIsoTime(origin);
            sum_->columns.push_back(c.source + " -> t_s (seconds from the first row), metadata time_origin");
          } else {
            sum_->columns.push_back(c.source + " -> t_s (seconds)");
          }
          break;
        }
        case Role::kOtg: {
          int first = -1;
          std::size_t first_row = 0;
          for (std::size_t r = 0; r < nrows; ++r) {
            const std::string s = Lower(Trim(col[r]->text));
            int v;
            if (s == "true" || s == "1" || s == "yes") v = 1;
            else if (s == "false" || s == "0" || s == "no") v = 0;
            else Fail(line_of(r), col[r]->col, "column '" + c.source + "' must be TRUE or FALSE, got '" + std::string(Trim(col[r]->text)) + "'");
            if (first < 0) first = v, first_row = r;
            else if (v != first)
              Fail(line_of(r), col[r]->col,
                   "'" + c.source + "' changes within the export (line " + std::to_string(line_of(first_row)) +
                       " has " + (first ? "TRUE" : "FALSE") + "): one export is one station, oriented to gravity or not");
          }
          log_.metadata[kLeveledKey] = first == 1 ? "true" : "false";
          sum_->columns.push_back(c.source + " -> metadata oriented_to_gravity: " + (first == 1 ? "true" : "false"));
          break;
        }
        case Role::kDelete: {
          for (std::size_t r = 0; r < nrows; ++r)
            if (!Trim(col[r]->text).empty())
              Fail(line_of(r), col[r]->col,
                   "'" + (c.source.empty() ? std::string("(unnamed last column)") : c.source) + "' is not empty ('" +
                       std::string(Trim(col[r]->text)) +
                       "'): the point is marked for deletion; delete it in the measurement software or remove the row");
          sum_->columns.push_back((c.source.empty() ? std::string("(trailing separator)") : c.source) + " -> ignored (empty)");
          break;
        }
        case Role::kName: {
          for (std::size_t r = 0; r < nrows; ++r) {
            std::string s(Trim(col[r]->text));
            std::replace(s.begin(), s.end(), ',', ' ');
            names.push_back(s);
          }
          sum_->columns.push_back(c.source + " -> metadata point_names");
          break;
        }
      }
    }
    std::size_t missing = 0;
    log_.valid.assign(nrows, 1);
    for (std::size_t r = 0; r < nrows; ++r) {
      const bool ok = std::isfinite(xyz[0][r]) && std::isfinite(xyz[1][r]) && std::isfinite(xyz[2][r]);
      if (!ok) {
        for (auto& v : xyz) v[r] = kNaN;
        log_.valid[r] = 0;
        ++missing;
      }
    }
    if (!have_time) {
      for (std::size_t r = 0; r < nrows; ++r) t_s[r] = static_cast<double>(r);
      log_.metadata["time"] = "none (t_s is the point index)";
    }
    if (!names.empty()) {
      std::string joined;
      for (const auto& s : names) joined += (joined.empty() ? "" : ",") + s;
      log_.metadata["point_names"] = joined;
    }
    log_.t_s = std::move(t_s);
    log_.X_mm = std::move(xyz[0]);
    log_.Y_mm = std::move(xyz[1]);
    log_.Z_mm = std::move(xyz[2]);
    log_.station.assign(nrows, 0);
    log_.has_valid = true;
    log_.header = {"t_s", "X_mm", "Y_mm", "Z_mm", "valid"};
    for (const auto& ch : log_.extra) log_.header.push_back(ch.name);
    sum_->rows = nrows;
    sum_->missing_measurements = missing;
  }

  static std::string BadNumber(const std::string& cell) {
    const std::string t(Trim(cell));
    return t.empty() ? "empty value in " : "non-numeric value '" + t + "' in ";
  }
  static std::string Shortest(double v) {
    char b[32];
    auto r = std::to_chars(b, b + sizeof b, v);
    return std::string(b, r.ptr);
  }
  static std::string MetaName(const Column& c) {
    std::string k = Token(c.source);
    for (char& ch : k) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return k.empty() ? "column" : k;
  }
  void MetaKey(const Column& c, const std::string& value) { log_.metadata[MetaName(c)] = value; }

  const Table& t_;
  ExportSummary* sum_;
  std::vector<Column> cols_;
  long header_line_ = 0;
  std::size_t first_data_ = 1;
  Log log_;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, 0, 0, "read error");
  return ss.str();
}

}  // namespace

Log ParseTrackerExport(std::string_view bytes, const std::string& name, const ExportOptions& options,
                       ExportSummary* summary) {
  ExportSummary local;
  ExportSummary* sum = summary ? summary : &local;
  *sum = ExportSummary{};
  const Text text = Decode(bytes, name);
  bool crlf = false;
  const Table t = Tabulate(text.utf8, name, &crlf);
  ExportFormat f = options.format;
  if (f == ExportFormat::kAuto) {
    f = DetectFromTable(t);
    if (f == ExportFormat::kAuto)
      throw InputError(name, t.lines.front().number, 1,
                       "not a tracker export this toolkit knows (Leica CSV with `X  [mm]` columns, or a point list "
                       "name,X,Y,Z[,time]); give --format to force one");
  }
  sum->format = f;
  sum->encoding = text.encoding;
  sum->crlf = crlf;
  sum->separator = t.sep;
  ExportParser p(t, sum);
  Log log = p.Run(f);
  log.metadata["source_encoding"] = text.encoding;
  log.sha256 = Sha256Hex(bytes);
  return log;
}

Log ReadTrackerExport(const std::string& path, const ExportOptions& options, ExportSummary* summary) {
  const std::string bytes = Slurp(path);
  return ParseTrackerExport(bytes, path, options, summary);
}

}  // namespace libfit::io
