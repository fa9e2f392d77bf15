// deflect compensate COMP.json [--in POSES.csv] [--out OUT.csv] [--forward]
// (docs/cli.md). Built on libfit::runtime::Compensator, so what it
// prints is what the controller computes: each row is one control cycle after
// Reset() (no rate limit across rows), default CompensatorOptions unless
// --refuse / --max-dz-mm say otherwise.
//
// Inverse (default): input z_mm, x_mm, theta_deg and every channel the model
// needs; output = input columns verbatim + dz_mm (the fitted sag at the row's
// z) + z_cmd_mm (the command: z' - dz(z') = z_mm by default, z_mm + dz_mm with --eq9).
// --forward: input z_cmd_mm instead of z_mm; output adds z_mm and dz_mm.
#include <charconv>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/table.hpp"
#include "libfit/model/lag.hpp"
#include "libfit/runtime/compensator.hpp"

namespace {

namespace rt = libfit::runtime;
using libfit::io::InputError;

struct Args {
  std::string comp, in, out;
  bool forward = false;
  bool refuse = false;
  bool exact = false;  // the default since contract v1.1; accepted for scripts
  bool eq9 = false;
  bool lag_filter = false;  // run the lag channels' filters over the rows in t_s order
  double max_dz_mm = rt::CompensatorOptions{}.max_abs_dz_mm;
};

std::string Shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

int Run(const Args& a) {
  rt::CompensatorOptions options;
  options.envelope_policy = a.refuse ? rt::EnvelopePolicy::kRefuse : rt::EnvelopePolicy::kClamp;
  options.max_abs_dz_mm = a.max_dz_mm;
  options.eq9 = a.eq9;
  if (a.lag_filter) options.lag_filter = rt::LagFilter::kCompensator;
  std::string why;
  if (!options.IsValid(&why)) throw InputError("", 0, 0, "invalid option: " + why);
  libfit::io::OutputSet outputs;
  outputs.AddInput(a.comp);
  outputs.AddInput(a.in);
  if (!a.out.empty()) outputs.Reserve(a.out);
  rt::Compensator comp;
  rt::LoadError le;
  if (comp.LoadPath(a.comp, options, &le) != rt::LoadStatus::kOk)
    throw InputError(a.comp, le.line, le.column, le.message);
  // dz_mm is the fitted sag dz(z, x, theta, ...) at the row's z, the model
  // itself; under the default exact inverse the command adds dz(z') instead,
  // so z_cmd_mm - z_mm = dz(z_cmd_mm). Eq. 9 evaluates dz at z: the same pass.
  rt::CompensatorOptions at_z_options = options;
  at_z_options.eq9 = true;
  rt::Compensator at_z;
  if (!a.forward && !a.eq9 && at_z.Load(comp.file(), at_z_options, &le) != rt::LoadStatus::kOk)
    throw InputError(a.comp, le.line, le.column, le.message);

  const libfit::io::Table t = libfit::io::Table::Read(a.in.empty() ? "-" : a.in);
  const std::string need = "the compensation model " + a.comp;
  const int cz = t.Require(a.forward ? "z_cmd_mm" : "z_mm", a.forward ? "--forward" : "compensate");
  const int cx = t.Require("x_mm", need);
  const int ct = t.Require("theta_deg", need);
  const int ctime = a.lag_filter ? t.Require("t_s", "--lag-filter") : -1;
  std::vector<int> cch;
  for (const auto& name : comp.channel_names()) {
    // --lag-filter: the slot of "COLUMN:lag<tau>s" takes COLUMN's raw
    // readings and the compensator filters them over the rows' t_s, as the
    // controller does per cycle (docs/runtime.md).
    std::string column;
    if (a.lag_filter && libfit::model::ParseLagChannel(name, &column, nullptr)) {
      cch.push_back(t.Require(column, "--lag-filter of " + name));
      continue;
    }
    // A lagged channel "COLUMN:lag<tau>s" (model/lag.hpp) absent from the
    // input: each row is a static pose, at steady state, where the lag's
    // output equals its input, so COLUMN itself is used.
    if (t.Find(name) < 0 && libfit::model::ParseLagChannel(name, &column, nullptr) && t.Find(column) >= 0) {
      std::cerr << "deflect: note: " << name << " is not in " << t.name() << "; each pose is taken at steady state, "
                << "where it equals " << column << "\n";
      cch.push_back(t.Find(column));
      continue;
    }
    cch.push_back(t.Require(name, need));
  }
  const std::vector<std::string> added =
      a.forward ? std::vector<std::string>{"z_mm", "dz_mm"} : std::vector<std::string>{"dz_mm", "z_cmd_mm"};
  for (const auto& name : added)
    if (t.Find(name) >= 0)
      throw InputError(t.name(), t.header_line(), 0, "input already has a column \"" + name + "\" (the output adds it)");

  std::string out;
  for (std::size_t k = 0; k < t.header().size(); ++k) out += (k ? "," : "") + t.header()[k];
  for (const auto& name : added) out += "," + name;
  out += "\n";
  std::vector<double> ch(cch.size());
  long clamped = 0, capped = 0, held = 0, first_clamped = 0, first_capped = 0, first_held = 0;
  double t_prev_s = 0.0;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const double z = t.Number(r, cz), x = t.Number(r, cx), th = t.Number(r, ct);
    for (std::size_t k = 0; k < cch.size(); ++k) ch[k] = t.Number(r, cch[k]);
    if (a.lag_filter) {
      const double t_s = t.Number(r, ctime);
      if (!std::isfinite(t_s))
        throw InputError(t.name(), t.Line(r), t.Column(r, ctime), "t_s is not a number (--lag-filter)");
      if (r > 0 && t_s < t_prev_s)
        throw InputError(t.name(), t.Line(r), t.Column(r, ctime),
                         "t_s goes back in time: --lag-filter needs the rows in time order");
      const double dt_s = r > 0 ? t_s - t_prev_s : 0.0;
      t_prev_s = t_s;
      for (rt::Compensator* c : {&comp, &at_z}) {
        if (!c->loaded()) continue;
        const rt::StepResult sr = c->Step(dt_s, ch.data());
        if (static_cast<int>(sr.status) < 0)
          throw InputError(t.name(), t.Line(r), 0, std::string("lag filter failed: ") + rt::ToString(sr.status));
        if (c == &comp && (sr.flags & rt::kFlagSensorHeld) && held++ == 0) first_held = t.Line(r);
      }
    }
    comp.Reset();
    rt::Status st;
    std::uint32_t flags;
    double v1, v2;
    if (a.forward) {
      const rt::ForwardResult f = comp.Forward(z, x, th, ch.data());
      st = f.status;
      flags = f.flags;
      v1 = f.z_mm;
      v2 = f.dz_mm;
    } else {
      const rt::InverseResult f = comp.Inverse(z, x, th, ch.data());
      st = f.status;
      flags = f.flags;
      v1 = f.dz_mm;
      v2 = f.z_cmd_mm;
      if (!a.eq9 && static_cast<int>(st) >= 0) {
        at_z.Reset();
        const rt::InverseResult m = at_z.Inverse(z, x, th, ch.data());
        if (static_cast<int>(m.status) < 0)
          throw InputError(t.name(), t.Line(r), 0, std::string("compensation failed: ") + rt::ToString(m.status));
        v1 = m.dz_mm;
      }
    }
    if (st == rt::Status::kRefused)
      throw InputError(t.name(), t.Line(r), 0, "pose outside the compensation envelope (--refuse)");
    if (static_cast<int>(st) < 0)
      throw InputError(t.name(), t.Line(r), 0, std::string("compensation failed: ") + rt::ToString(st));
    if (flags & rt::kFlagClamped) {
      if (clamped++ == 0) first_clamped = t.Line(r);
    }
    if (flags & rt::kFlagDzCapped) {
      if (capped++ == 0) first_capped = t.Line(r);
    }
    for (std::size_t k = 0; k < t.header().size(); ++k) {
      if (k) out += ",";
      out += t.Cell(r, static_cast<int>(k));
    }
    out += "," + Shortest(v1) + "," + Shortest(v2) + "\n";
  }
  if (clamped > 0)
    std::cerr << "deflect: warning: " << clamped << " of " << t.rows()
              << " rows outside the compensation envelope; dz evaluated at the nearest envelope point (first: "
              << t.name() << ":" << first_clamped << ")\n";
  if (held > 0)
    std::cerr << "deflect: warning: " << held << " of " << t.rows()
              << " rows had a lag channel's sensor reading missing; its filter held its state (first: " << t.name()
              << ":" << first_held << ")\n";
  if (capped > 0)
    std::cerr << "deflect: warning: " << capped << " of " << t.rows() << " rows had |dz| capped at "
              << Shortest(options.max_abs_dz_mm) << " mm (first: " << t.name() << ":" << first_capped << ")\n";
  (a.out.empty() ? outputs.Stdout() : outputs.Add(a.out)) << out;
  outputs.Commit();
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("compensate", "Apply a compensation file to poses (z' = z + dz with z' - dz(z') = z, or --forward z' -> z)", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("comp", a->comp, "Compensation file (COMP.json)")->required();
  sub.add_option("--in", a->in, "Poses CSV: z_mm,x_mm,theta_deg + the model's channels (default stdin)");
  sub.add_option("--out", a->out, "Output CSV (default stdout)");
  sub.add_flag("--forward", a->forward, "Input has z_cmd_mm; output adds z_mm (forward kinematics)");
  sub.add_flag("--refuse", a->refuse, "A pose outside the envelope is an error (default: clamp and warn)");
  sub.add_option("--max-dz-mm", a->max_dz_mm, "Safety cap on |dz| in mm (default 50)");
  auto* eq9 = sub.add_flag("--eq9", a->eq9,
                           "Paper Eq. 9, z' = z_r + dz(z_r) (default: exact, z' - dz(z') = z_r with dz the fitted sag "
                           "at the motor z)");
  sub.add_flag("--lag-filter", a->lag_filter,
               "The rows are a time series (t_s column, in time order): a lagged channel COLUMN:lag<tau>s is "
               "filtered from COLUMN's readings as the controller does (default: each row a static pose at steady "
               "state)");
  sub.add_flag("--exact", a->exact, "The exact inverse (the default; kept for scripts)")->excludes(eq9);
  return std::function<int()>([a] { return Run(*a); });
});
