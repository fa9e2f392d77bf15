#include "libfit/io/log_writer.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "libfit/io/output_set.hpp"

namespace libfit::io {

bool WriteOptions::IsValid(std::string* error) const {
  for (int d : {time_decimals, axis_decimals, xyz_decimals, extra_decimals}) {
    if (d < 0 || d > 12) {
      if (error != nullptr) *error = "decimals must be in [0, 12]";
      return false;
    }
  }
  return true;
}

namespace {

// Appends v in fixed notation; "-0.000" becomes "0.000". NaN/inf: empty cell
// (callers check finiteness of required columns before).
void AppendFixed(std::string& s, double v, int decimals) {
  if (!std::isfinite(v)) return;
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, decimals);
  if (r.ec != std::errc()) throw std::invalid_argument("log writer: number too large to format");
  const char* b = buf;
  if (*b == '-') {
    bool zero = true;
    for (const char* p = b + 1; p < r.ptr; ++p)
      if (*p != '0' && *p != '.') zero = false;
    if (zero) ++b;
  }
  s.append(b, static_cast<std::size_t>(r.ptr - b));
}

void AppendInt(std::string& s, long v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  s.append(buf, static_cast<std::size_t>(r.ptr - buf));
}

struct Col {
  std::string name;
  const std::vector<double>* d = nullptr;     // double column
  const std::vector<int>* i = nullptr;        // station
  const std::vector<std::uint8_t>* u = nullptr;  // valid
  int decimals = 4;
  bool xyz = false;                           // empty when the row has no measurement
  double offset = 0.0;                        // added (t_s clock offset)
};

void CheckLength(const Log& log, const Col& c) {
  const std::size_t n = log.size();
  const std::size_t m = c.d ? c.d->size() : c.i ? c.i->size() : c.u->size();
  if (m != n)
    throw std::invalid_argument("log writer: column " + c.name + " has " + std::to_string(m) +
                                " rows, t_s has " + std::to_string(n));
}

void WriteColumns(std::ostream& out, const Log& log, const std::vector<Col>& cols,
                  const std::string& extra_comment) {
  for (const Col& c : cols) CheckLength(log, c);
  std::string s;
  s.reserve(1 << 16);
  for (const auto& [k, v] : log.metadata) s += "# " + k + ": " + v + "\n";
  if (!extra_comment.empty()) s += extra_comment;
  for (std::size_t j = 0; j < cols.size(); ++j) {
    if (j) s += ',';
    s += cols[j].name;
  }
  s += '\n';
  const bool has_valid = log.valid.size() == log.size();
  const std::size_t n = log.size();
  for (std::size_t r = 0; r < n; ++r) {
    bool measured = !has_valid || log.valid[r] != 0;
    for (const Col& c : cols)
      if (c.xyz && !std::isfinite((*c.d)[r])) measured = false;
    for (std::size_t j = 0; j < cols.size(); ++j) {
      const Col& c = cols[j];
      if (j) s += ',';
      if (c.d) {
        const double v = (*c.d)[r];
        if (c.xyz) {
          if (measured) AppendFixed(s, v, c.decimals);
        } else {
          if (!std::isfinite(v))
            throw std::invalid_argument("log writer: non-finite " + c.name + " at row " + std::to_string(r));
          AppendFixed(s, v + c.offset, c.decimals);
        }
      } else if (c.i) {
        AppendInt(s, (*c.i)[r]);
      } else {
        AppendInt(s, (*c.u)[r] != 0 && measured ? 1 : 0);
      }
    }
    s += '\n';
    if (s.size() > (1u << 16) - 512) {
      out.write(s.data(), static_cast<std::streamsize>(s.size()));
      s.clear();
    }
  }
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
}

Col D(const std::string& name, const std::vector<double>& v, int dec, bool xyz = false, double off = 0.0) {
  Col c;
  c.name = name;
  c.d = &v;
  c.decimals = dec;
  c.xyz = xyz;
  c.offset = off;
  return c;
}

void CheckOptions(const WriteOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("log writer: " + err);
}

void AddControllerColumns(std::vector<Col>& cols, const Log& log, const WriteOptions& o) {
  cols.push_back(D("z_mm", log.z_mm, o.axis_decimals));
  cols.push_back(D("theta_deg", log.theta_deg, o.axis_decimals));
  cols.push_back(D("x_mm", log.x_mm, o.axis_decimals));
  if (log.has_T) cols.push_back(D("T_mm", log.T_mm, o.axis_decimals));
}

void AddTrackerColumns(std::vector<Col>& cols, const Log& log, const WriteOptions& o) {
  cols.push_back(D("X_mm", log.X_mm, o.xyz_decimals, true));
  cols.push_back(D("Y_mm", log.Y_mm, o.xyz_decimals, true));
  cols.push_back(D("Z_mm", log.Z_mm, o.xyz_decimals, true));
}

void AddStationValid(std::vector<Col>& cols, const Log& log) {
  if (log.has_station) {
    Col c;
    c.name = "station";
    c.i = &log.station;
    cols.push_back(c);
  }
  if (log.has_valid) {
    Col c;
    c.name = "valid";
    c.u = &log.valid;
    cols.push_back(c);
  }
}

void AddExtras(std::vector<Col>& cols, const Log& log, const WriteOptions& o) {
  if (log.has_comp) cols.push_back(D("comp_mm", log.comp_mm, o.axis_decimals));
  for (const Channel& ch : log.extra) cols.push_back(D(ch.name, ch.values, o.extra_decimals));
}

}  // namespace

void WriteLog(std::ostream& out, const Log& log, const WriteOptions& o) {
  CheckOptions(o);
  std::vector<Col> cols{D("t_s", log.t_s, o.time_decimals)};
  AddControllerColumns(cols, log, o);
  AddTrackerColumns(cols, log, o);
  AddStationValid(cols, log);
  AddExtras(cols, log, o);
  WriteColumns(out, log, cols, "");
}

void WriteTrackerLog(std::ostream& out, const Log& log, double clock_offset_s, const WriteOptions& o) {
  CheckOptions(o);
  std::vector<Col> cols{D("t_s", log.t_s, o.time_decimals, false, clock_offset_s)};
  AddTrackerColumns(cols, log, o);
  AddStationValid(cols, log);
  if (o.tracker_channels)
    for (const Channel& ch : log.extra) cols.push_back(D(ch.name, ch.values, o.extra_decimals));
  WriteColumns(out, log, cols, "");
}

void WriteControllerLog(std::ostream& out, const Log& log, double clock_offset_s, const WriteOptions& o) {
  CheckOptions(o);
  std::vector<Col> cols{D("t_s", log.t_s, o.time_decimals, false, clock_offset_s)};
  AddControllerColumns(cols, log, o);
  AddExtras(cols, log, o);
  WriteColumns(out, log, cols, "");
}

void WriteLogFile(const std::string& path, const Log& log, const WriteOptions& o) {
  OutputSet out;
  WriteLog(out.Add(path), log, o);
  out.Commit();
}

void WriteTrackerLogFile(const std::string& path, const Log& log, double clock_offset_s, const WriteOptions& o) {
  OutputSet out;
  WriteTrackerLog(out.Add(path), log, clock_offset_s, o);
  out.Commit();
}

void WriteControllerLogFile(const std::string& path, const Log& log, double clock_offset_s,
                            const WriteOptions& o) {
  OutputSet out;
  WriteControllerLog(out.Add(path), log, clock_offset_s, o);
  out.Commit();
}

}  // namespace libfit::io
