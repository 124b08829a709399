#include "common/cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "common/config_error.h"
#include "common/durable_file.h"

namespace qdfleet {

CommandLine::CommandLine(std::string program, std::string synopsis, std::string description,
                         std::vector<CliOption> options)
    : program_(std::move(program)),
      synopsis_(std::move(synopsis)),
      description_(std::move(description)),
      options_(std::move(options)) {}

const CliOption* CommandLine::find(const std::string& name) const {
  for (const auto& o : options_)
    if (o.name == name) return &o;
  return nullptr;
}

bool CommandLine::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << help_text();
      return false;
    }
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      positionals_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    bool inline_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const CliOption* opt = find(name);
    if (opt == nullptr)
      throw ConfigError("unknown option --" + name + " (see " + program_ + " --help)");
    if (opt->metavar.empty()) {
      if (inline_value) throw ConfigError("option --" + name + " takes no value");
      value = "1";
    } else if (!inline_value) {
      if (i + 1 >= argc) throw ConfigError("option --" + name + " needs a value " + opt->metavar);
      value = argv[++i];
    }
    auto& slot = values_[name];
    if (!slot.empty() && opt->metavar.empty()) continue;  // a switch twice is still on
    if (!slot.empty() && !opt->repeatable)
      throw ConfigError("option --" + name + " given more than once");
    slot.push_back(value);
  }
  return true;
}

std::string CommandLine::get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second.back();
}

const std::vector<std::string>& CommandLine::all(const std::string& name) const {
  static const std::vector<std::string> empty;
  const auto it = values_.find(name);
  return it == values_.end() ? empty : it->second;
}

long CommandLine::get_int(const std::string& name, long fallback, long min, long max) const {
  if (!has(name)) return fallback;
  const std::string v = get(name);
  errno = 0;
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || x < min || x > max)
    throw ConfigError("--" + name + ": expected an integer in [" + std::to_string(min) + ", " +
                      std::to_string(max) + "], got '" + v + "'");
  return x;
}

double CommandLine::get_double(const std::string& name, double fallback, double min,
                               double max) const {
  if (!has(name)) return fallback;
  const std::string v = get(name);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x) || x < min || x > max) {
    std::ostringstream os;
    os << "--" << name << ": expected a number in [" << min << ", " << max << "], got '" << v
       << "'";
    throw ConfigError(os.str());
  }
  return x;
}

std::string CommandLine::help_text() const {
  std::ostringstream os;
  os << "usage: " << program_ << " " << synopsis_ << "\n\n" << description_ << "\n\noptions:\n";
  for (const auto& o : options_) {
    std::string left = "  --" + o.name + (o.metavar.empty() ? "" : " " + o.metavar);
    os << left;
    if (left.size() < 26) os << std::string(26 - left.size(), ' ');
    else os << "\n" << std::string(26, ' ');
    os << o.help << (o.repeatable ? " (repeatable)" : "") << "\n";
  }
  os << "  --help                  show this help and exit\n";
  os << "\nexit codes: 0 success, 1 failure (an output file could not be written, or an internal error), 2 bad input (config, flags, checkpoint)\n";
  return os.str();
}

int run_cli(const std::string& program, const std::function<int(int, char**)>& body, int argc, char** argv) {
  try {
    return body(argc, argv);
  } catch (const ConfigError& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 2;
  } catch (const OutputError& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << program << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace qdfleet
