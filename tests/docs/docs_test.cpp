// The documentation cannot drift from the code:
//  - docs/cli.md has a section "## `deflect <cmd>`" for every subcommand that
//    `deflect --help` lists (and none for a subcommand that does not exist),
//    and each section's option table (rows "| `--name ...` | ... |") lists
//    exactly the options `deflect <cmd> --help` prints (minus -h,--help);
//  - docs/formats.md names every top-level key of the REPORT.json that
//    `deflect fit` writes on a bundled dataset, and every key one level down
//    in the sections every report has (samples, uncompensated, baseline,
//    final), and the keys of `verdict` and `clock`;
//  - every fenced `deflect ...` command of README.md and docs/*.md whose input
//    files are in the repository (data/...) or written by an earlier command
//    of the same page runs, in a temporary directory, and exits 0 (1 only for
//    a `check` / `diff` gate);
//  - `--clock-offset` with the documented value for data/split reproduces the
//    estimate (one sign convention).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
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

TEST(Docs, VerdictAndClockKeysDocumented) {
  ASSERT_TRUE(fs::exists(kDeflect)) << kDeflect;
  if (!HasSubcommand("fit")) GTEST_SKIP() << "`deflect fit` is not registered in this build";
  const fs::path dir = fs::temp_directory_path() / ("deflect_docs_keys_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string comp = (dir / "comp.json").string(), rep = (dir / "report.json").string();
  int rc = 0;
  Capture(kDeflect + " fit --tracker " + kSource + "/data/split/tracker.csv --controller " + kSource +
              "/data/split/controller.csv --quiet --out " + comp + " --report " + rep,
          &rc);
  ASSERT_EQ(rc, 0);
  std::ifstream f(rep);
  const nlohmann::json r = nlohmann::json::parse(f);
  fs::remove_all(dir);
  const std::string md = ReadText(fs::path(kSource) / "docs" / "formats.md");
  for (const char* sec : {"verdict", "clock"}) {
    ASSERT_TRUE(r.contains(sec) && r[sec].is_object()) << sec;
    for (auto it = r[sec].begin(); it != r[sec].end(); ++it)
      EXPECT_TRUE(Mentions(md, it.key())) << "docs/formats.md does not mention REPORT.json key `" << sec << "." << it.key() << "`";
  }
}

// ---- The documented commands run -------------------------------------------

struct DocCommand {
  std::string page;  // repository-relative
  int line = 0;
  std::string text;                  // as documented
  std::vector<std::string> args;     // after "deflect", inputs made absolute
  bool gate = false;                 // exit 1 allowed (a check / diff gate)
};

// Options whose value is a file or directory the command writes.
bool IsOutputOption(const std::string& o) {
  static const std::set<std::string> k = {"--out",   "--report",  "--plots", "--html",  "--json",  "--plot",
                                          "--truth", "--truth-rows", "--program", "--poses", "--sigma", "--split"};
  return k.count(o) > 0;
}

bool LooksLikePath(const std::string& t) {
  if (t.empty() || t[0] == '-') return false;
  if (t.find('/') != std::string::npos) return true;
  for (const char* e : {".csv", ".json", ".png", ".html", ".h", ".txt"})
    if (t.size() > std::strlen(e) && t.compare(t.size() - std::strlen(e), std::string::npos, e) == 0) return true;
  return false;
}

// Fenced lines ("```" blocks and 4-space indented blocks) starting with
// "deflect " (or "$ deflect "), continuation lines joined, comments cut.
std::vector<std::pair<int, std::string>> FencedDeflectLines(const std::string& md) {
  std::vector<std::pair<int, std::string>> out;
  const auto lines = Lines(md);
  bool fence = false;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::string l = lines[i];
    if (!l.empty() && l.back() == '\r') l.pop_back();
    const std::size_t ind = l.find_first_not_of(' ');
    if (ind == std::string::npos) continue;
    if (l.compare(ind, 3, "```") == 0) {
      fence = !fence;
      continue;
    }
    if (!fence && ind < 4) continue;
    std::string t = l.substr(ind);
    if (t.rfind("$ ", 0) == 0) t = t.substr(2);
    if (t.rfind("deflect ", 0) != 0) continue;
    const int at = static_cast<int>(i) + 1;
    while (!t.empty() && t.back() == '\\' && i + 1 < lines.size()) {
      t.pop_back();
      while (!t.empty() && t.back() == ' ') t.pop_back();
      std::string next = lines[++i];
      const std::size_t n = next.find_first_not_of(' ');
      t += ' ';
      if (n != std::string::npos) t += next.substr(n);
    }
    const std::size_t hash = t.find(" #");
    if (hash != std::string::npos) t = t.substr(0, hash);
    while (!t.empty() && t.back() == ' ') t.pop_back();
    out.emplace_back(at, t);
  }
  return out;
}

// Pages with commands, in a fixed order.
std::vector<std::string> DocPages() {
  std::vector<std::string> pages = {"README.md"};
  std::vector<std::string> docs;
  for (const auto& e : fs::directory_iterator(fs::path(kSource) / "docs"))
    if (e.path().extension() == ".md") docs.push_back("docs/" + e.path().filename().string());
  std::sort(docs.begin(), docs.end());
  pages.insert(pages.end(), docs.begin(), docs.end());
  return pages;
}

// The commands of one page that can run here: every input is in the
// repository or written by an earlier runnable command of the page. Absolute
// paths (/tmp/...) are moved into the work directory. *skipped gets the rest.
std::vector<DocCommand> RunnableCommands(const std::string& page, std::vector<std::string>* skipped) {
  std::vector<DocCommand> out;
  std::set<std::string> written;  // work-directory-relative outputs so far
  const std::string md = ReadText(fs::path(kSource) / page);
  const std::vector<std::string> page_lines = Lines(md);
  for (const auto& [line, text] : FencedDeflectLines(md)) {
    std::istringstream in(text);
    std::vector<std::string> tok;
    for (std::string t; in >> t;) tok.push_back(t);
    bool ok = tok.size() >= 2;
    for (const auto& t : tok)
      if (t.find_first_of("|<>;&$`'\"*?()[]") != std::string::npos || t.find("...") != std::string::npos)
        ok = false;  // shell syntax or a usage synopsis ([optional], ...): not run
    DocCommand c{page, line, text, {}, false};
    std::set<std::string> outs;
    int out_values = 0;
    for (std::size_t k = 1; ok && k < tok.size(); ++k) {
      std::string t = tok[k];
      const bool is_output = out_values > 0;
      if (out_values > 0) --out_values;
      if (t.rfind("--", 0) == 0) {
        if (IsOutputOption(t)) out_values = t == "--split" ? 2 : 1;
        if (t == "--max-rms" || t == "--max-abs") c.gate = tok[1] == "check" || tok[1] == "diff";
        c.args.push_back(t);
        continue;
      }
      if (!LooksLikePath(t)) {
        c.args.push_back(t);
        continue;
      }
      if (t[0] == '/') t = "abs" + t;  // /tmp/log.csv -> abs/tmp/log.csv in the work directory
      std::string key = t;
      while (!key.empty() && key.back() == '/') key.pop_back();
      if (is_output) {
        if (key.rfind("data/", 0) == 0 || key.rfind("docs/", 0) == 0 || key.find("..") != std::string::npos) {
          ADD_FAILURE() << page << ":" << line << ": a documented command writes into the repository: " << text;
          ok = false;
        }
        outs.insert(key);
        c.args.push_back(t);
      } else if (written.count(key)) {
        c.args.push_back(t);
      } else if (key.rfind("abs/", 0) != 0 && fs::exists(fs::path(kSource) / key)) {
        c.args.push_back((fs::path(kSource) / t).string());
      } else {
        ok = false;  // a placeholder (LOG.csv) or a file of the user's
      }
    }
    if (!ok) {
      if (skipped) skipped->push_back(page + ":" + std::to_string(line) + ": " + text);
      continue;
    }
    // A gate may exit 1 only where the page says so, within the 8 lines after.
    if (c.gate) {
      bool said = false;
      for (int k = line; k < line + 8 && k < static_cast<int>(page_lines.size()); ++k)
        said = said || page_lines[static_cast<std::size_t>(k)].find("exits 1") != std::string::npos ||
               page_lines[static_cast<std::size_t>(k)].find("exit 1") != std::string::npos;
      c.gate = said;
    }
    written.insert(outs.begin(), outs.end());
    out.push_back(std::move(c));
  }
  return out;
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// At least this many documented commands run (no vacuous pass).
constexpr std::size_t kMinDocumentedCommands = 20;

TEST(Docs, DocumentedCommandsAreFound) {
  std::size_t n = 0;
  std::vector<std::string> skipped;
  for (const auto& p : DocPages()) {
    const auto cmds = RunnableCommands(p, &skipped);
    n += cmds.size();
    std::cout << p << ": " << cmds.size() << " runnable documented command(s)\n";
  }
  for (const auto& s : skipped) std::cout << "  not run (input not in the repository): " << s << "\n";
  EXPECT_GE(n, kMinDocumentedCommands);
  // The extractor itself.
  const auto l = FencedDeflectLines(
      "text deflect fit no\n\n    deflect fit a.csv \\\n        --out b.json   # c\n```\n$ deflect validate\n```\n");
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].second, "deflect fit a.csv --out b.json");
  EXPECT_EQ(l[1].second, "deflect validate");
}

class DocCommands : public ::testing::TestWithParam<std::string> {};

TEST_P(DocCommands, Run) {
  ASSERT_TRUE(fs::exists(kDeflect)) << kDeflect;
  const std::string page = GetParam();
  std::string tag = page;
  std::replace(tag.begin(), tag.end(), '/', '_');
  const fs::path dir = fs::temp_directory_path() / ("deflect_doc_cmds_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "abs" / "tmp");
  const auto cmds = RunnableCommands(page, nullptr);
  int ran = 0;
  for (const auto& c : cmds) {
    std::string cmd = "cd ";
    cmd += Quote(dir.string());
    cmd += " && ";
    cmd += Quote(kDeflect);
    for (const auto& a : c.args) {
      cmd += ' ';
      cmd += Quote(a);
      if (a.find('/') != std::string::npos && a[0] != '/') fs::create_directories((dir / a).parent_path());
    }
    const std::string log = (dir / "last_stderr.txt").string();
    const int st = std::system((cmd + " > /dev/null 2> " + Quote(log)).c_str());
    const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    ++ran;
    EXPECT_TRUE(rc == 0 || (rc == 1 && c.gate))
        << c.page << ":" << c.line << ": `" << c.text << "` exited " << rc << "\n" << ReadText(log);
  }
  std::cout << page << ": ran " << ran << " documented command(s)\n";
  EXPECT_EQ(ran, static_cast<int>(cmds.size()));
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Pages, DocCommands, ::testing::ValuesIn(DocPages()),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string n = i.param;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

// One sign convention: t_controller = t_tracker + S. For data/split the
// estimate is S = -12.3456 s (docs/formats.md, data/README.md), and giving
// that value to --clock-offset reproduces the estimated fit.
TEST(Docs, ClockOffsetSignMatchesEstimate) {
  ASSERT_TRUE(fs::exists(kDeflect)) << kDeflect;
  if (!HasSubcommand("fit")) GTEST_SKIP() << "`deflect fit` is not registered in this build";
  const fs::path dir = fs::temp_directory_path() / ("deflect_docs_clock_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string split = kSource + "/data/split/";
  auto fit = [&](const std::string& extra, const std::string& name, int* rc) {
    Capture(kDeflect + " fit --tracker " + split + "tracker.csv --controller " + split + "controller.csv --quiet --out " +
                (dir / (name + "_comp.json")).string() + " --report " + (dir / (name + "_report.json")).string() + " " +
                extra,
            rc);
    if (*rc != 0) return nlohmann::json();
    std::ifstream f(dir / (name + "_report.json"));
    return nlohmann::json::parse(f);
  };
  int rc_est = 0, rc_given = 0, rc_wrong = 0;
  const nlohmann::json est = fit("", "estimated", &rc_est);
  const nlohmann::json given = fit("--clock-offset -12.3456", "given", &rc_given);
  const nlohmann::json wrong = fit("--clock-offset 12.3456", "wrong", &rc_wrong);
  fs::remove_all(dir);
  ASSERT_EQ(rc_est, 0);
  ASSERT_EQ(rc_given, 0);
  const double s = est["clock"]["offset_s"].get<double>();
  EXPECT_NEAR(s, -12.3456, 1e-3) << "the documented offset of data/split";
  EXPECT_TRUE(est["clock"]["estimated"].get<bool>());
  EXPECT_FALSE(given["clock"]["estimated"].get<bool>());
  EXPECT_DOUBLE_EQ(given["clock"]["offset_s"].get<double>(), -12.3456);
  // Same fit: the residuals agree to a small fraction of the noise.
  const double a = est["final"]["rms_mm"].get<double>(), b = given["final"]["rms_mm"].get<double>();
  EXPECT_NEAR(a, b, 0.05 * a);
  EXPECT_EQ(est["samples"]["used"], given["samples"]["used"]);
  // The other sign is a different (wrong) merge: far fewer samples or a far worse fit.
  if (rc_wrong != 0) return;  // refused: also not the same fit
  const bool worse = wrong["samples"]["used"].get<double>() < 0.5 * est["samples"]["used"].get<double>() ||
                     wrong["final"]["rms_mm"].get<double>() > 5.0 * a;
  EXPECT_TRUE(worse) << wrong["samples"].dump() << " " << wrong["final"].dump();
}

}  // namespace
