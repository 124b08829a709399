// A small command-line parser shared by the qd-* programs: --flag VALUE, --flag=VALUE,
// repeatable flags, positionals, generated --help. Bad usage throws ConfigError (exit 2).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace qdfleet {

struct CliOption {
  std::string name;      // without the leading "--"
  std::string metavar;   // empty for a switch without a value
  std::string help;
  bool repeatable = false;
};

class CommandLine {
 public:
  CommandLine(std::string program, std::string synopsis, std::string description,
              std::vector<CliOption> options);

  // Returns false when --help was given (the help text has been printed to stdout).
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  // Last value of a flag, or `fallback` when absent.
  std::string get(const std::string& name, const std::string& fallback = "") const;
  const std::vector<std::string>& all(const std::string& name) const;
  const std::vector<std::string>& positionals() const { return positionals_; }
  std::string help_text() const;
  const std::string& program() const { return program_; }

  // Typed accessors; throw ConfigError naming the flag on a malformed or out-of-range value.
  long get_int(const std::string& name, long fallback, long min, long max) const;
  double get_double(const std::string& name, double fallback, double min, double max) const;

 private:
  const CliOption* find(const std::string& name) const;
  std::string program_, synopsis_, description_;
  std::vector<CliOption> options_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positionals_;
};

// Runs `body` and maps exceptions to the CLI exit codes: ConfigError -> 2 (bad input),
// anything else -> 1 (internal failure), with "program: error: ..." on stderr.
int run_cli(const std::string& program, const std::function<int(int, char**)>& body, int argc, char** argv);

}  // namespace qdfleet
