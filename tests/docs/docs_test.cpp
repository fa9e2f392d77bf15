// The documentation cannot drift from the code:
//  - docs/cli.md has a section "## `deflect <cmd>`" for every subcommand that
//    `deflect --help` lists (and none for a subcommand that does not exist),
//    and each section's option table (rows "| `--name ...` | ... |") lists
//    exactly the options `deflect <cmd> --help` prints (minus -h,--help);
//  - docs/formats.md names every top-level key of the REPORT.json that
//    `deflect fit` writes on a bundled dataset, and every key one level down
//    in the contract's sections (samples, uncompensated, baseline, final).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
const std::string kDeflect = LIBFIT_BINARY_DIR "/apps/deflect";
const std::string kSource = LIBFIT_SOURCE_DIR;

// Runs a command, returns stdout; *rc gets the exit status.
std::string Capture(const std::string& cmd, int* rc) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>/dev/null").c_str(), "r");
  if (!p) {
    *rc = -1;
    return out;
  }
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  *rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// Names listed under the "Subcommands:" heading of `deflect --help`.
std::vector<std::string> Subcommands() {
  int rc = 0;
  const std::string help = Capture(kDeflect + " --help", &rc);
  EXPECT_EQ(rc, 0) << help;
  std::vector<std::string> cmds;
  bool in = false;
  const std::regex row(R"(^\s+([a-z][a-z0-9_-]*)\s)");
  for (const auto& l : Lines(help)) {
    if (l.rfind("Subcommands:", 0) == 0) {
      in = true;
      continue;
    }
    if (in && !l.empty() && l[0] != ' ') in = false;
    std::smatch m;
    if (in && std::regex_search(l, m, row)) cmds.push_back(m[1]);
  }
  return cmds;
}

// Long options ("--name") and short ones ("-x") listed under "Options:" of a
// CLI11 help text; -h,--help excluded.
std::set<std::string> HelpOptions(const std::string& help) {
  std::set<std::string> opts;
  bool in = false;
  const std::regex lead(R"(^\s+(--?[A-Za-z0-9][^\s]*))");  // "  -h,--help  ..." / "  --out TEXT"
  for (const auto& l : Lines(help)) {
    if (l.rfind("Options:", 0) == 0) {
      in = true;
      continue;
    }
    if (in && !l.empty() && l[0] != ' ') in = false;
    std::smatch m;
    if (!in || !std::regex_search(l, m, lead)) continue;
    std::stringstream names(m[1].str());
    for (std::string n; std::getline(names, n, ',');)
      if (n != "-h" && n != "--help" && !n.empty()) opts.insert(n);
  }
  return opts;
}

// docs/cli.md sections: "## `deflect NAME`" -> section text.
std::map<std::string, std::string> CliSections(const std::string& md) {
  std::map<std::string, std::string> sec;
  const std::regex head(R"(^## `deflect ([a-z][a-z0-9_-]*)`)");
  std::string cur;
  for (const auto& l : Lines(md)) {
    std::smatch m;
    if (std::regex_search(l, m, head)) {
      cur = m[1];
      sec[cur];
      continue;
    }
    if (l.rfind("## ", 0) == 0) cur.clear();
    if (!cur.empty()) sec[cur] += l + "\n";
  }
  return sec;
}

// Options in a section's option table: rows starting with "| `-".
std::set<std::string> TableOptions(const std::string& section) {
  std::set<std::string> opts;
  const std::regex row(R"(^\|\s*`(--?[A-Za-z0-9][A-Za-z0-9-]*))");
  for (const auto& l : Lines(section)) {
    std::smatch m;
    if (std::regex_search(l, m, row)) opts.insert(m[1]);
  }
  return opts;
}

TEST(Docs, CliReferenceMatchesHelp) {
  ASSERT_TRUE(fs::exists(kDeflect)) << kDeflect;
  const std::string md = ReadText(fs::path(kSource) / "docs" / "cli.md");
  ASSERT_FALSE(md.empty()) << "docs/cli.md missing";
  const auto sections = CliSections(md);
  const auto cmds = Subcommands();
  ASSERT_GE(cmds.size(), 1u) << "no subcommands parsed from deflect --help";
  for (const auto& c : cmds) {
    SCOPED_TRACE("deflect " + c);
    auto it = sections.find(c);
    ASSERT_NE(it, sections.end()) << "docs/cli.md has no section \"## `deflect " << c << "`\"";
    int rc = 0;
    const std::string help = Capture(kDeflect + " " + c + " --help", &rc);
    EXPECT_EQ(rc, 0) << help;
    const auto want = HelpOptions(help);
    const auto have = TableOptions(it->second);
    for (const auto& o : want)
      EXPECT_TRUE(have.count(o)) << "docs/cli.md `deflect " << c << "` lacks option " << o << " (in --help)";
    for (const auto& o : have)
      EXPECT_TRUE(want.count(o)) << "docs/cli.md `deflect " << c << "` documents " << o << ", which --help does not list";
    // Positionals of the usage line ("Usage: deflect fit [OPTIONS] [logs...]") appear in the section too.
    EXPECT_NE(it->second.find("deflect " + c), std::string::npos) << "no usage example";
  }
  for (const auto& [name, text] : sections) {
    bool known = false;
    for (const auto& c : cmds) known = known || c == name;
    EXPECT_TRUE(known) << "docs/cli.md documents `deflect " << name << "`, which is not a registered subcommand";
  }
}

// The parser itself: one CLI11-style help text with a wrapped option line.
TEST(Docs, HelpParserReadsWrappedOptions) {
  const std::string help =
      "Write x\nUsage: deflect export [OPTIONS] comp\n\nPositionals:\n  comp TEXT REQUIRED   File\n\n"
      "Options:\n  -h,--help    Print\n  --format TEXT:{a,b} REQUIRED\n              a or b\n"
      "  -o,--out TEXT   Output\n  --forward   Flag\n";
  EXPECT_EQ(HelpOptions(help), (std::set<std::string>{"--format", "-o", "--out", "--forward"}));
  const std::string table =
      "| option | meaning |\n|---|---|\n| `COMP.json` | file |\n| `--format legacy-csv\\|c-header` | f |\n"
      "| `-o` | short |\nText mentioning `--other` outside the table.\n";
  EXPECT_EQ(TableOptions(table), (std::set<std::string>{"--format", "-o"}));
}

bool HasSubcommand(const std::string& name) {
  for (const auto& c : Subcommands())
    if (c == name) return true;
  return false;
}

// "`key`" appears in the text.
bool Mentions(const std::string& md, const std::string& key) { return md.find("`" + key + "`") != std::string::npos; }

TEST(Docs, ReportKeysDocumented) {
  ASSERT_TRUE(fs::exists(kDeflect)) << kDeflect;
  ASSERT_TRUE(HasSubcommand("fit")) << "`deflect fit` is not registered: REPORT.json keys cannot be checked";
  const fs::path dir = fs::temp_directory_path() / ("deflect_docs_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string comp = (dir / "comp.json").string(), rep = (dir / "report.json").string();
  int rc = 0;
  Capture(kDeflect + " fit " + kSource + "/data/clean/log.csv --quiet --out " + comp + " --report " + rep, &rc);
  ASSERT_EQ(rc, 0);
  std::ifstream f(rep);
  const nlohmann::json r = nlohmann::json::parse(f);
  fs::remove_all(dir);
  const std::string md = ReadText(fs::path(kSource) / "docs" / "formats.md");
  ASSERT_FALSE(md.empty()) << "docs/formats.md missing";
  ASSERT_TRUE(r.is_object());
  for (auto it = r.begin(); it != r.end(); ++it) {
    EXPECT_TRUE(Mentions(md, it.key())) << "docs/formats.md does not mention REPORT.json key `" << it.key() << "`";
    const bool contract = it.key() == "samples" || it.key() == "uncompensated" || it.key() == "baseline" || it.key() == "final";
    if (!contract || !it->is_object()) continue;
    for (auto jt = it->begin(); jt != it->end(); ++jt)
      EXPECT_TRUE(Mentions(md, jt.key()))
          << "docs/formats.md does not mention REPORT.json key `" << it.key() << "." << jt.key() << "`";
  }
}

}  // namespace
