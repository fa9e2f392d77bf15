// Compensation file: write/read round trip, canonical form, checksum, every
// load error kind with its exact message, random corruptions, the load-time
// check of the legacy table (the projection itself: tests/export).
#include <gtest/gtest.h>

#include <algorithm>

#include <cstring>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "fixtures.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/json.hpp"
#include "libfit/runtime/sha256.hpp"
#include "sweep.hpp"

namespace libfit::runtime {
namespace {

using exporter::SerializeCompFile;
using testing::GeneralComp;
using testing::PaperComp;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(CompFile, RoundTripPaper) {
  const CompFile f = PaperComp();
  const std::string text = SerializeCompFile(f);
  CompFile g;
  LoadError e;
  ASSERT_EQ(LoadCompFile(text, &g, &e), LoadStatus::kOk) << e.Format();
  EXPECT_EQ(g.model.variables(), f.model.variables());
  EXPECT_EQ(g.model.coefficients(), f.model.coefficients());
  EXPECT_EQ(g.x_max_mm, f.x_max_mm);
  EXPECT_EQ(g.provenance.robot_id, f.provenance.robot_id);
  EXPECT_EQ(g.provenance.metadata, f.provenance.metadata);
  EXPECT_EQ(g.provenance.fit_summary, f.provenance.fit_summary);
  ASSERT_EQ(g.envelope.size(), f.envelope.size());
  // Serialising what was read gives the same bytes.
  EXPECT_EQ(SerializeCompFile(g), text);
}

TEST(CompFile, RoundTripGeneralDropsNuisance) {
  const CompFile f = GeneralComp();
  const std::string text = SerializeCompFile(f);
  CompFile g;
  LoadError e;
  ASSERT_EQ(LoadCompFile(text, &g, &e), LoadStatus::kOk) << e.Format();
  const std::vector<std::string> expect = {"z_mm", "x_mm", "theta_deg", "payload_kg", "arm_id"};
  EXPECT_EQ(g.model.variables(), expect);
  EXPECT_EQ(g.model.blocks().size(), f.model.blocks().size() - 1);
  EXPECT_EQ(SerializeCompFile(g), text);
}

// The writer is SerializeCompFile (the CLI writes its text atomically with
// its other outputs: tests/cli); invalid content never becomes text.
TEST(CompFile, SerializeRefusesInvalidContentAndPathLoads) {
  const std::string dir = std::string(LIBFIT_BINARY_DIR) + "/comp_file_test_dir";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/comp.json";
  std::ofstream(path, std::ios::binary) << SerializeCompFile(PaperComp());
  CompFile g;
  ASSERT_EQ(LoadCompFilePath(path, &g, static_cast<LoadError*>(nullptr)), LoadStatus::kOk);
  EXPECT_EQ(SerializeCompFile(g), ReadAll(path));
  CompFile bad = PaperComp();
  bad.x_max_mm = -1.0;
  EXPECT_THROW(SerializeCompFile(bad), std::invalid_argument);
  // A directory is named as one, not parsed as a truncated file.
  LoadError e;
  EXPECT_EQ(LoadCompFilePath(dir, &g, &e), LoadStatus::kIoError);
  EXPECT_NE(e.Format().find("is a directory"), std::string::npos) << e.Format();
  std::filesystem::remove_all(dir);
}

// Re-signs a modified document the way the format defines it.
std::string Sign(Json doc) {
  doc.Erase("checksum_sha256");
  doc.Set("checksum_sha256", Sha256Hex(WriteJson(doc, JsonStyle::kCompact)));
  return WriteJson(doc, JsonStyle::kPretty);
}

Json Parsed(const std::string& text) {
  Json j;
  JsonError e;
  EXPECT_TRUE(ParseJson(text, &j, &e)) << e.message;
  return j;
}

// Mutable member access for editing parsed documents.
Json& M(Json& j, const char* key) {
  Json* v = const_cast<Json*>(j.Find(key));
  if (v == nullptr) throw std::logic_error(std::string("test: no key ") + key);
  return *v;
}
Json& Block0(Json& d) { return M(M(d, "model"), "blocks").array().at(0); }

std::string LoadMessage(const std::string& text, LoadStatus* st) {
  CompFile g;
  LoadError e;
  *st = LoadCompFile(text, &g, &e);
  return e.Format();
}

// Every theta basis a fit can export (the base models and the diagnosis'
// runout terms) survives the file: same dz at random poses, same bytes; a
// cosine's phase is kept, and a bad one is refused with its position.
TEST(CompFile, RoundTripThetaBases) {
  CompFile f = PaperComp();
  model::Model& m = f.model;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  int k = 0;
  for (const model::Basis& b : {model::Basis::Fourier(2), model::Basis::FourierAc(3), model::Basis::PeriodicSpline(6),
                                model::Basis::Cosine(3, -120.0)}) {
    model::Block blk;
    blk.name = "theta term " + std::to_string(k++);
    blk.factors.push_back({model::kSlotX, model::Basis::Power({2}, f.x_max_mm)});
    blk.factors.push_back({model::kSlotTheta, b});
    const int i = m.AddBlock(std::move(blk));
    const auto& added = m.blocks()[static_cast<std::size_t>(i)];
    for (int c = 0; c < added.size; ++c) m.coefficients()[static_cast<std::size_t>(added.offset + c)] = u(rng);
  }
  const std::string text = SerializeCompFile(f);
  CompFile g;
  LoadError e;
  ASSERT_EQ(LoadCompFile(text, &g, &e), LoadStatus::kOk) << e.Format();
  EXPECT_EQ(SerializeCompFile(g), text);
  const model::Basis& cs = g.model.blocks().back().factors.back().basis;
  ASSERT_EQ(cs.kind(), model::BasisKind::kCosine);
  EXPECT_EQ(cs.order(), 3);
  EXPECT_EQ(cs.phase_deg(), -120.0);
  std::uniform_real_distribution<double> z(0.0, f.z_max_mm), x(0.0, f.x_max_mm), th(-180.0, 180.0);
  for (int s = 0; s < 200; ++s) {
    const double in[3] = {z(rng), x(rng), th(rng)};
    EXPECT_NEAR(g.model.Evaluate(in), f.model.Evaluate(in), 1e-12);
  }
  Json d = Parsed(text);
  Json& fac = M(M(d, "model"), "blocks").array().back();
  Json& cos_factor = M(fac, "factors").array().back();
  LoadStatus st;
  for (double order : {0.0, 17.0}) {
    cos_factor.Set("order", order);
    const std::string bad = Sign(d);
    const std::string msg = LoadMessage(bad, &st);
    EXPECT_NE(msg.find(".order\" out of range: " + std::to_string(static_cast<int>(order)) + " (1..16)"), std::string::npos) << msg;
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
  cos_factor.Set("order", 3.0);
  for (double phase : {400.0, -361.0}) {
    cos_factor.Set("phase_deg", phase);
    const std::string bad = Sign(d);
    const std::string msg = LoadMessage(bad, &st);
    EXPECT_NE(msg.find(".phase_deg\" out of range: "), std::string::npos) << msg;
    EXPECT_EQ(msg.find(":0:"), std::string::npos) << "located: " << msg;
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
}

// The diagnosis' completion of a base at the measured directions
// (Basis::Harmonics) survives the file; a bad harmonic, phase or length is
// refused at the element that is wrong.
TEST(CompFile, RoundTripHarmonics) {
  CompFile f = PaperComp();
  model::Model& m = f.model;
  model::Block blk;
  blk.name = "cos{1@90,2}(theta)*(x/xm)^2*(1,z/zm)";
  blk.factors.push_back({model::kSlotTheta, model::Basis::Harmonics({{1, 90.0}, {2, 0.0}, {3, -120.0}})});
  blk.factors.push_back({model::kSlotX, model::Basis::Power({2}, f.x_max_mm)});
  blk.factors.push_back({model::kSlotZ, model::Basis::Power({0, 1}, f.z_max_mm)});
  const int i = m.AddBlock(std::move(blk));
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const auto& added = m.blocks()[static_cast<std::size_t>(i)];
  for (int c = 0; c < added.size; ++c) m.coefficients()[static_cast<std::size_t>(added.offset + c)] = u(rng);
  const std::string text = SerializeCompFile(f);
  CompFile g;
  LoadError e;
  ASSERT_EQ(LoadCompFile(text, &g, &e), LoadStatus::kOk) << e.Format();
  EXPECT_EQ(SerializeCompFile(g), text);
  const model::Basis& hb = g.model.blocks().back().factors.front().basis;
  ASSERT_EQ(hb.kind(), model::BasisKind::kHarmonics);
  EXPECT_EQ(hb.params(), (std::vector<double>{1.0, 90.0, 2.0, 0.0, 3.0, -120.0}));
  std::uniform_real_distribution<double> z(0.0, f.z_max_mm), x(0.0, f.x_max_mm), th(-180.0, 180.0);
  for (int s = 0; s < 200; ++s) {
    const double in[3] = {z(rng), x(rng), th(rng)};
    EXPECT_NEAR(g.model.Evaluate(in), f.model.Evaluate(in), 1e-12);
  }
  struct Bad {
    const char* key;  // the array changed
    std::vector<double> value;
    std::string expect;
    const char* at;   // the key whose line the error names
  };
  for (const Bad& b : {Bad{"harmonics", {1, 2, 17}, ".harmonics[2]\" must be an integer in 1..16, found 17", "harmonics"},
                       Bad{"harmonics", {1, 2.5, 3}, ".harmonics[1]\" must be an integer in 1..16, found 2.5", "harmonics"},
                       Bad{"phases_deg", {90, 0, 361}, ".phases_deg[2]\" out of range: 361 (-360..360)", "phases_deg"},
                       Bad{"phases_deg", {90, 0}, "must have the same length, 1..32, found 3 and 2", "phases_deg"},
                       Bad{"harmonics", {}, "must have the same length, 1..32, found 0 and 3", "harmonics"}}) {
    Json d = Parsed(text);
    Json& fac = M(M(M(d, "model"), "blocks").array().back(), "factors").array().front();
    fac.Set(b.key, Json::NumberArray(b.value.begin(), b.value.end()));
    const std::string bad = Sign(d);
    LoadStatus st;
    const std::string msg = LoadMessage(bad, &st);
    EXPECT_NE(msg.find(b.expect), std::string::npos) << msg;
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
    // Located at the wrong array's line: the last line naming that key.
    const std::size_t at = bad.rfind(std::string("\"") + b.at + "\"");
    ASSERT_NE(at, std::string::npos);
    const long line = 1 + static_cast<long>(std::count(bad.begin(), bad.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
    EXPECT_EQ(msg.rfind(std::to_string(line) + ":", 0), 0u) << "expected line " << line << ": " << msg;
  }
}

TEST(CompFile, ChecksumIsShaOfCompactContent) {
  const std::string text = SerializeCompFile(PaperComp());
  Json doc = Parsed(text);
  const std::string sum = doc.Find("checksum_sha256")->string();
  doc.Erase("checksum_sha256");
  EXPECT_EQ(sum, Sha256Hex(WriteJson(doc, JsonStyle::kCompact)));
  EXPECT_EQ(Sign(Parsed(text)), text);
}

TEST(CompFileErrors, EveryKindExactMessage) {
  const std::string good = SerializeCompFile(PaperComp());
  LoadStatus st;
  // Truncated.
  EXPECT_EQ(LoadMessage(good.substr(0, 40), &st), "3:9: truncated file: unexpected end of input in a string");
  EXPECT_EQ(st, LoadStatus::kParseError);
  // Not JSON at all.
  EXPECT_EQ(LoadMessage("{\n  \"format\": x\n}\n", &st), "2:13: invalid JSON: unexpected character, expected a value");
  EXPECT_EQ(st, LoadStatus::kParseError);
  // Unknown schema version.
  {
    Json d = Parsed(good);
    d.Set("format", "deflect-comp/2");
    EXPECT_EQ(LoadMessage(Sign(d), &st), "2:13: unknown format \"deflect-comp/2\", this build reads \"deflect-comp/1\"");
    EXPECT_EQ(st, LoadStatus::kUnknownFormat);
    d.Erase("format");
    EXPECT_EQ(LoadMessage(Sign(d), &st), "1:1: not a deflect compensation file: no \"format\" key");
    EXPECT_EQ(st, LoadStatus::kUnknownFormat);
  }
  // Hand-edited layout.
  {
    std::string t = good;
    t.insert(t.find("\"inputs\""), " ");
    EXPECT_EQ(LoadMessage(t, &st), "3:3: file is not in canonical form (edited after export?); re-export it with deflect");
    EXPECT_EQ(st, LoadStatus::kNotCanonical);
  }
  // Checksum mismatch: a changed coefficient digit.
  {
    Json d = Parsed(good);
    const std::string sum = d.Find("checksum_sha256")->string();
    d.Set("x_max_mm", 1501.0);
    std::string t = WriteJson(d, JsonStyle::kPretty);
    Json d2 = d;
    d2.Erase("checksum_sha256");
    const std::string actual = Sha256Hex(WriteJson(d2, JsonStyle::kCompact));
    long line, col;
    LineColumn(t, t.find("\"" + sum + "\""), &line, &col);
    EXPECT_EQ(LoadMessage(t, &st), std::to_string(line) + ":" + std::to_string(col) + ": checksum mismatch: the file says " +
                                       sum + ", its content hashes to " + actual);
    EXPECT_EQ(st, LoadStatus::kChecksumMismatch);
  }
  // Missing key.
  {
    Json d = Parsed(good);
    d.Erase("x_max_mm");
    EXPECT_EQ(LoadMessage(Sign(d), &st), "1:1: missing key \"x_max_mm\"");
    EXPECT_EQ(st, LoadStatus::kMissingKey);
  }
  {
    Json d = Parsed(good);
    d.Erase("checksum_sha256");
    EXPECT_EQ(LoadMessage(WriteJson(d, JsonStyle::kPretty), &st), "1:1: missing key \"checksum_sha256\"");
    EXPECT_EQ(st, LoadStatus::kMissingKey);
  }
  {
    Json d = Parsed(good);
    Block0(d).Erase("coefficients_mm");
    const std::string t = Sign(d);
    long line, col;
    LineColumn(t, t.find("{", t.find("\"blocks\"")), &line, &col);
    EXPECT_EQ(LoadMessage(t, &st), std::to_string(line) + ":" + std::to_string(col) +
                                       ": missing key \"model.blocks[0].coefficients_mm\"");
    EXPECT_EQ(st, LoadStatus::kMissingKey);
  }
  // Wrong type.
  {
    Json d = Parsed(good);
    d.Set("z_max_mm", "2200");
    const std::string t = Sign(d);
    long line, col;
    LineColumn(t, t.find("\"2200\""), &line, &col);
    EXPECT_EQ(LoadMessage(t, &st), std::to_string(line) + ":" + std::to_string(col) +
                                       ": \"z_max_mm\" must be a number, found a string");
    EXPECT_EQ(st, LoadStatus::kWrongType);
  }
  // Invalid value: unknown basis.
  {
    Json d = Parsed(good);
    M(Block0(d), "factors").array().at(0).Set("basis", "spline9");
    const std::string t = Sign(d);
    long line, col;
    LineColumn(t, t.find("\"spline9\""), &line, &col);
    EXPECT_EQ(LoadMessage(t, &st), std::to_string(line) + ":" + std::to_string(col) +
                                       ": \"model.blocks[0].factors[0].basis\": unknown basis \"spline9\"");
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
  // Invalid value: coefficient count.
  {
    Json d = Parsed(good);
    const std::vector<double> two = {1.0, 2.0};
    Block0(d).Set("coefficients_mm", Json::NumberArray(two.begin(), two.end()));
    const std::string t = Sign(d);
    long line, col;
    LineColumn(t, t.find("[1, 2]"), &line, &col);
    EXPECT_EQ(LoadMessage(t, &st), std::to_string(line) + ":" + std::to_string(col) +
                                       ": \"model.blocks[0].coefficients_mm\" has 2 values, the factors need 12");
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
}

// Value checks of the loader name the offending value's line:column.
TEST(CompFileErrors, ValueErrorsCarryPosition) {
  const std::string good = SerializeCompFile(GeneralComp());
  LoadStatus st;
  auto at = [](const std::string& t, std::size_t off) {
    long line, col;
    LineColumn(t, off, &line, &col);
    return std::to_string(line) + ":" + std::to_string(col) + ": ";
  };
  for (const char* key : {"x_max_mm", "z_max_mm"}) {
    for (double v : {0.0, -1500.0}) {
      Json d = Parsed(good);
      d.Set(key, v);
      const std::string t = Sign(d);
      const std::size_t off = t.find(std::string("\"") + key + "\": ") + std::strlen(key) + 4;
      EXPECT_EQ(LoadMessage(t, &st), at(t, off) + key + " must be a finite number > 0, got " + (v == 0.0 ? "0" : "-1500"));
      EXPECT_EQ(st, LoadStatus::kInvalidValue);
    }
  }
  {
    Json d = Parsed(good);
    M(d, "envelope").Erase("payload_kg");
    const std::string t = Sign(d);
    EXPECT_EQ(LoadMessage(t, &st), at(t, t.find("{", t.find("\"envelope\""))) + "envelope lacks model variable \"payload_kg\"");
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
  // Format() with a file name keeps it in front of the position.
  LoadError e{LoadStatus::kInvalidValue, 4, 15, "x_max_mm must be a finite number > 0, got 0", "comp.json"};
  EXPECT_EQ(e.Format(), "comp.json:4:15: x_max_mm must be a finite number > 0, got 0");
  e.line = e.column = 0;
  EXPECT_EQ(e.Format(), "comp.json: x_max_mm must be a finite number > 0, got 0");
}

TEST(CompFileErrors, NonMonotonicRejected) {
  // delta growing by 3 mm per mm of z at x = x_max: z' = z_r + dz falls with z_r.
  CompFile f = PaperComp();
  const std::string good = SerializeCompFile(f);
  Json d = Parsed(good);
  Json& c = M(Block0(d), "coefficients_mm");
  for (int j = 0; j < 4; ++j) c.array()[static_cast<std::size_t>(8 + j)] = Json(-2.0 * testing::kZMax);
  LoadStatus st;
  const std::string msg = LoadMessage(Sign(d), &st);
  EXPECT_EQ(st, LoadStatus::kNonMonotonic);
  EXPECT_EQ(msg.rfind("coefficients make z' non-monotonic in z_r inside the envelope: dz'/dz_r bound ", 0), 0u) << msg;
  // And the writer refuses to produce such a file.
  CompFile bad = PaperComp();
  for (int j = 0; j < 4; ++j) bad.model.coefficients()[static_cast<std::size_t>(8 + j)] = -2.0 * testing::kZMax;
  std::string err;
  EXPECT_FALSE(ValidateCompFile(bad, &err));
  EXPECT_THROW(SerializeCompFile(bad), std::invalid_argument);
}

// Random corruptions of a valid file (byte flips, replacements, truncations,
// deletions, insertions) must all be rejected with a message, never crash.
TEST(CompFileErrors, RandomCorruptionsRejected) {
  const std::string good = SerializeCompFile(GeneralComp());
  std::mt19937_64 rng(test::Seed());
  const int n = test::Sweeps();
  int rejected = 0;
  std::array<int, 10> by_status{};
  for (int i = 0; i < n; ++i) {
    std::string t = good;
    const int kind = static_cast<int>(rng() % 5);
    const std::size_t pos = rng() % t.size();
    switch (kind) {
      case 0: t[pos] = static_cast<char>(t[pos] ^ (1 << (rng() % 8))); break;  // bit flip
      case 1: {                                                                 // byte replacement
        char c;
        do c = static_cast<char>(rng()); while (c == t[pos]);
        t[pos] = c;
        break;
      }
      case 2: t.resize(pos); break;                                             // truncation
      case 3: t.erase(pos, 1 + rng() % 8); break;                               // deletion
      case 4: t.insert(pos, 1, static_cast<char>(rng())); break;                // insertion
    }
    CompFile g;
    LoadError e;
    const LoadStatus st = LoadCompFile(t, &g, &e);
    ASSERT_NE(st, LoadStatus::kOk) << "corruption " << i << " kind " << kind << " at " << pos << " accepted";
    ASSERT_FALSE(e.message.empty());
    ++by_status[static_cast<std::size_t>(st)];
    ++rejected;
  }
  EXPECT_EQ(rejected, n);
  std::printf("corruptions rejected: %d of %d (parse %d, format %d, canonical %d, checksum %d, other %d)\n", rejected, n,
              by_status[2], by_status[3], by_status[4], by_status[5],
              rejected - by_status[2] - by_status[3] - by_status[4] - by_status[5]);
}

// A file edited with its checksum recomputed still has to agree with itself:
// the legacy table is what the model projects to (else export, which prints
// the table, and compensate, which uses the model, disagree).
TEST(CompFileErrors, LegacyTableMustAgreeWithTheModel) {
  const std::string good = SerializeCompFile(GeneralComp());
  LoadStatus st;
  auto edit_delta = [&](auto&& f) {
    Json d = Parsed(good);
    for (auto& row : M(M(d, "legacy"), "delta_mm").array())
      for (auto& v : row.array()) v = Json(f(v.number()));
    return Sign(d);
  };
  auto at_delta = [](const std::string& t) {
    long line, col;
    LineColumn(t, t.find("\"delta_mm\": ") + std::strlen("\"delta_mm\": "), &line, &col);
    return std::to_string(line) + ":" + std::to_string(col) + ": ";
  };
  {
    const std::string t = edit_delta([](double v) { return -v; });
    const std::string m = LoadMessage(t, &st);
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
    EXPECT_EQ(m.rfind(at_delta(t) + "\"legacy.delta_mm\" contradicts the model's coefficients", 0), 0u) << m;
  }
  {
    const std::string t = edit_delta([](double v) { return v + 1e-3; });
    EXPECT_NE(LoadMessage(t, &st).find("contradicts the model's coefficients"), std::string::npos);
  }
  {  // one delta edited by 0.1 um: the correction of that delta alone sees it
    Json d = Parsed(good);
    Json& v = M(M(d, "legacy"), "delta_mm").array().at(1).array().at(2);
    v = Json(v.number() + 1e-4);
    EXPECT_NE(LoadMessage(Sign(d), &st).find("contradicts the model's coefficients"), std::string::npos);
    EXPECT_EQ(st, LoadStatus::kInvalidValue);
  }
  {  // rounding of another build (1e-12 mm) is not an edit
    const std::string t = edit_delta([](double v) { return v + 1e-12; });
    EXPECT_EQ(LoadMessage(t, &st), "");
    EXPECT_EQ(st, LoadStatus::kOk);
  }
  {
    Json d = Parsed(good);
    Json& rms = M(M(d, "legacy"), "projection_rms_mm");
    rms = Json(rms.number() * 1.1);
    EXPECT_NE(LoadMessage(Sign(d), &st).find("\"legacy\" projection figures contradict the model"), std::string::npos);
  }
  {  // a coefficient edited, the table left: the same contradiction seen from the model
    Json d = Parsed(good);
    Json& c = M(Block0(d), "coefficients_mm").array().at(0);
    c = Json(c.number() + 0.5);
    EXPECT_NE(LoadMessage(Sign(d), &st).find("contradicts the model's coefficients"), std::string::npos);
  }
}

}  // namespace
}  // namespace libfit::runtime
