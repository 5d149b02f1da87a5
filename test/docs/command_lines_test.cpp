// Every command line README.md, CONTRIBUTING.md and docs/*.md show — in ```sh blocks and in inline code —
// that runs quadcrl, quadcrld, soiamd (bare, as $q or as build/release/bin/NAME) or a
// scripts/ command is checked against the program itself: each subcommand must be one the
// program lists in its --help, each option one its --help lists (CLI11 stops at --help
// before it looks at the other options, so the test reads the help instead of parsing).
// A script must answer --help with exit code 0, and each option of the line must appear in
// that text. `a | b | c` after a subcommand lists alternative subcommands (the docs pipe
// nothing into other programs); `[...]` marks optional parts; `…` or `...` ends what is
// checked of a line.
#include <sys/wait.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
const fs::path kSource = QUADCRL_SOURCE_DIR;
const fs::path kBinary = QUADCRL_BINARY_DIR;

struct DocLine {
  std::string where;  // file:line
  std::string text;
};

std::vector<fs::path> doc_files() {
  std::vector<fs::path> files{kSource / "README.md", kSource / "CONTRIBUTING.md"};
  for (const auto& entry : fs::directory_iterator(kSource / "docs"))
    if (entry.path().extension() == ".md") files.push_back(entry.path());
  return files;
}

// The inline code spans of one line of Markdown.
std::vector<std::string> inline_code(const std::string& line) {
  std::vector<std::string> spans;
  for (std::size_t open = line.find('`'); open != std::string::npos; open = line.find('`', open)) {
    const std::size_t close = line.find('`', open + 1);
    if (close == std::string::npos) break;
    spans.push_back(line.substr(open + 1, close - open - 1));
    open = close + 1;
  }
  return spans;
}

// The shell lines of ```sh blocks (continuations joined) and every inline code span.
std::vector<DocLine> doc_lines(const fs::path& file) {
  std::vector<DocLine> out;
  std::istringstream in(quadcrl::test::file_text(file));
  bool in_sh = false, in_other = false;
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    const std::string where = fs::relative(file, kSource).string() + ":" + std::to_string(number);
    if (line.starts_with("```")) {
      if (in_sh || in_other)
        in_sh = in_other = false;
      else
        (line == "```sh" ? in_sh : in_other) = true;
      continue;
    }
    if (in_other) continue;
    if (!in_sh) {
      for (const std::string& span : inline_code(line)) out.push_back({where, span});
      continue;
    }
    if (!out.empty() && out.back().text.ends_with('\\') && out.back().where.starts_with("sh ")) {
      out.back().text.back() = ' ';
      out.back().text += line;
    } else {
      out.push_back({"sh " + where, line});
    }
  }
  return out;
}

// Shell words: quotes kept together (and removed), a word starting with # ends the line.
std::vector<std::string> words_of(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  bool any = false;
  char quote = 0;
  for (const char c : text) {
    if (quote) {
      if (c == quote)
        quote = 0;
      else
        word += c;
    } else if (c == '"' || c == '\'') {
      quote = c;
      any = true;
    } else if (c == ' ' || c == '\t') {
      if (any || !word.empty()) words.push_back(word);
      word.clear();
      any = false;
    } else if (c == '#' && word.empty() && !any) {
      break;
    } else {
      word += c;
    }
  }
  if (any || !word.empty()) words.push_back(word);
  return words;
}

// "quadcrl", "quadcrld", "soiamd" or "scripts/NAME" for a word that runs one; else empty.
std::string program_of(const std::string& word) {
  if (word == "$q") return "quadcrl";
  for (const std::string name : {"quadcrl", "quadcrld", "soiamd"})
    if (word == name || word.ends_with("/bin/" + name)) return name;
  if (word.starts_with("scripts/") && word.size() > 8 && word.find('/', 8) == std::string::npos) return word;
  return "";
}

bool ends_command(const std::string& word) {
  return word == "&" || word == "&&" || word == ";" || word == "||" || word.starts_with(">") || word.starts_with("2>") ||
         word.starts_with("<");
}

bool is_option(const std::string& word) {
  return word.size() > 1 && word[0] == '-' && (std::isalpha(static_cast<unsigned char>(word[1])) || word[1] == '-');
}

// One invocation: the program and the words that follow it (brackets removed).
struct Invocation {
  std::string program;
  std::vector<std::string> words;
};

// `segment` after the previous invocation's last subcommand: "PROG a b | c" is PROG a c.
Invocation alternative_of(Invocation previous, const std::vector<std::string>& segment) {
  std::size_t keep = 0;
  while (keep + 1 < previous.words.size() && !is_option(previous.words[keep + 1])) ++keep;
  previous.words.resize(keep);
  previous.words.insert(previous.words.end(), segment.begin(), segment.end());
  return previous;
}

// Adds the invocation one segment between pipes makes (environment assignments skipped);
// false when the segment is neither a program nor an alternative of the previous one.
bool add_segment(std::vector<std::string> segment, std::vector<Invocation>& out) {
  while (!segment.empty() && segment.front().find('=') != std::string::npos && !is_option(segment.front()))
    segment.erase(segment.begin());
  if (segment.empty()) return true;
  if (const std::string program = program_of(segment.front()); !program.empty()) {
    out.push_back({program, std::vector<std::string>(segment.begin() + 1, segment.end())});
    return true;
  }
  if (out.empty() || out.back().words.empty() || is_option(segment.front())) return false;
  out.push_back(alternative_of(out.back(), segment));
  return true;
}

// The invocations of one line: "PROG a b | c | d" is PROG a b, PROG a c and PROG a d.
std::vector<Invocation> invocations(const std::string& text) {
  std::vector<Invocation> out;
  std::vector<std::string> segment;
  for (std::string word : words_of(text)) {
    if (word == "|") {
      if (!add_segment(segment, out)) return out;
      segment.clear();
      continue;
    }
    if (ends_command(word) || word.find("…") != std::string::npos || word.find("...") != std::string::npos) break;
    std::erase(word, '[');
    std::erase(word, ']');
    if (!word.empty()) segment.push_back(word);
  }
  add_segment(segment, out);
  return out;
}

struct Output {
  int exit_code = -1;
  std::string text;
};

Output run(const std::string& command) {
  Output out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  char buffer[4096];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) out.text.append(buffer, n);
  out.exit_code = WEXITSTATUS(::pclose(pipe));
  return out;
}

// A program's --help for a subcommand path, run once.
const Output& help_of(const std::string& program, const std::vector<std::string>& path) {
  static std::map<std::string, Output> cache;
  std::string command = program.starts_with("scripts/") ? (kSource / program).string() : (kBinary / "bin" / program).string();
  for (const std::string& p : path) command += " " + p;
  command += " --help";
  const auto found = cache.find(command);
  return found != cache.end() ? found->second : cache.emplace(command, run(command)).first->second;
}

// The lines of a CLI11 help section ("Options:", "Subcommands:") up to the next blank line.
std::vector<std::string> section(const std::string& help, const std::string& title) {
  std::vector<std::string> lines;
  std::istringstream in(help);
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line == title)
      inside = true;
    else if (line.empty())
      inside = false;
    else if (inside)
      lines.push_back(line);
  }
  return lines;
}

std::string first_word(const std::string& line) {
  std::istringstream words(line);
  std::string word;
  words >> word;
  return word;
}

std::set<std::string> cli11_subcommands(const std::string& help) {
  std::set<std::string> names;
  for (const std::string& line : section(help, "Subcommands:")) names.insert(first_word(line));
  return names;
}

// "-h,--help" and "--task TEXT=hover" list -h, --help and --task.
std::set<std::string> cli11_options(const std::string& help) {
  std::set<std::string> names;
  for (const std::string& line : section(help, "Options:")) {
    std::istringstream names_of_line(first_word(line));
    for (std::string name; std::getline(names_of_line, name, ',');)
      if (is_option(name)) names.insert(name.substr(0, name.find('=')));
  }
  return names;
}

// Whether `option` appears in free text as a whole word.
bool mentions(const std::string& text, const std::string& option) {
  for (std::size_t at = text.find(option); at != std::string::npos; at = text.find(option, at + 1)) {
    const std::size_t end = at + option.size();
    const bool starts = at == 0 || !(std::isalnum(static_cast<unsigned char>(text[at - 1])) || text[at - 1] == '-');
    const bool ends =
        end == text.size() || !(std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '-' || text[end] == '_');
    if (starts && ends) return true;
  }
  return false;
}

std::string option_name(const std::string& word) { return word.substr(0, word.find('=')); }

// What is wrong with one invocation of a script; empty when nothing is.
std::vector<std::string> problems_of_script(const Invocation& call) {
  const Output& help = help_of(call.program, {});
  if (help.exit_code != 0 || help.text.empty()) return {call.program + " --help exits with " + std::to_string(help.exit_code)};
  std::vector<std::string> problems;
  for (const std::string& word : call.words)
    if (is_option(word) && !mentions(help.text, option_name(word)))
      problems.push_back(call.program + ": " + option_name(word) + " is not in its --help");
  return problems;
}

// The same for quadcrl, quadcrld or soiamd, subcommand by subcommand.
std::vector<std::string> problems_of_program(const Invocation& call) {
  std::vector<std::string> path, problems;
  const Output* help = &help_of(call.program, path);
  auto name = [&] {
    std::string n = call.program;
    for (const std::string& p : path) n += " " + p;
    return n;
  };
  for (const std::string& word : call.words) {
    if (help->exit_code != 0) return {name() + " --help exits with " + std::to_string(help->exit_code)};
    if (is_option(word)) {
      if (!cli11_options(help->text).contains(option_name(word)))
        problems.push_back(name() + ": unknown option " + option_name(word));
      continue;
    }
    const std::set<std::string> subcommands = cli11_subcommands(help->text);
    if (subcommands.empty()) continue;  // a positional argument or an option's value
    if (!subcommands.contains(word)) return {name() + ": unknown subcommand " + word};
    path.push_back(word);
    help = &help_of(call.program, path);
    if (help->text.find("(not in this build") != std::string::npos) return problems;  // an optional part left out
  }
  return problems;
}

struct DocInvocation {
  std::string where;  // file:line: the line
  Invocation call;
};

std::vector<DocInvocation> all_invocations() {
  std::vector<DocInvocation> out;
  for (const fs::path& file : doc_files())
    for (const DocLine& line : doc_lines(file))
      for (Invocation& call : invocations(line.text)) out.push_back({line.where + ": " + line.text, std::move(call)});
  return out;
}

TEST(CommandLines, SplitsAlternativesBracketsAndComments) {
  const std::vector<Invocation> calls =
      invocations("$q soiam stats | save | load [--path P] | mode [learn|recall|both]   # x | y");
  ASSERT_EQ(calls.size(), 4u);
  EXPECT_EQ(calls[2].program, "quadcrl");
  EXPECT_EQ(calls[2].words, (std::vector<std::string>{"soiam", "load", "--path", "P"}));
  EXPECT_EQ(calls[3].words, (std::vector<std::string>{"soiam", "mode", "learn|recall|both"}));
  EXPECT_EQ(invocations("scripts/test -R NONE >/dev/null").at(0).words, (std::vector<std::string>{"-R", "NONE"}));
  EXPECT_EQ(invocations("$q metrics …, $q cancel job-1").at(0).words, (std::vector<std::string>{"metrics"}));
  EXPECT_EQ(invocations("--policy lstm").size(), 0u);
  EXPECT_EQ(invocations("scripts/bench-workers --configs \"serial sync:2\" --seconds 30").at(0).words,
            (std::vector<std::string>{"--configs", "serial sync:2", "--seconds", "30"}));
}

TEST(CommandLines, FindsAnUnknownSubcommandAndOption) {
  EXPECT_EQ(problems_of_program({"quadcrl", {"soiam", "stats", "--json"}}), std::vector<std::string>{});
  EXPECT_EQ(problems_of_program({"quadcrl", {"soiam", "nonsense"}}),
            std::vector<std::string>{"quadcrl soiam: unknown subcommand nonsense"});
  EXPECT_EQ(problems_of_program({"quadcrl", {"train", "--no-such-option", "1"}}),
            std::vector<std::string>{"quadcrl train: unknown option --no-such-option"});
  EXPECT_EQ(problems_of_script({"scripts/demo", {"--policy", "lstm", "--no-such-option"}}),
            std::vector<std::string>{"scripts/demo: --no-such-option is not in its --help"});
}

TEST(CommandLines, EveryDocumentedCommandLineExists) {
  const std::vector<DocInvocation> found = all_invocations();
  ASSERT_GT(found.size(), 50u);  // the docs show that many; fewer means the extraction broke
  RecordProperty("invocations", static_cast<int>(found.size()));
  for (const auto& [where, call] : found) {
    const std::vector<std::string> problems =
        call.program.starts_with("scripts/") ? problems_of_script(call) : problems_of_program(call);
    for (const std::string& p : problems) ADD_FAILURE() << where << "\n  " << p;
  }
}

}  // namespace
