#include "cli.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>

#include "vif/core/error.h"

namespace vif::cli {

Args::Args(const std::vector<std::string>& argv, const std::vector<Flag>& flags) {
  for (size_t i = 0; i < argv.size(); ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      help_ = true;
      continue;
    }
    if (a.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + a + "'");
    a = a.substr(2);
    std::optional<std::string> inline_value;
    if (const auto eq = a.find('='); eq != std::string::npos) {
      inline_value = a.substr(eq + 1);
      a = a.substr(0, eq);
    }
    const Flag* f = nullptr;
    for (const auto& fl : flags)
      if (fl.name == a) f = &fl;
    if (!f) throw UsageError("unknown flag '--" + a + "'");
    if (f->takes_value) {
      if (inline_value) {
        values_[a] = *inline_value;
      } else {
        if (i + 1 >= argv.size()) throw UsageError("flag '--" + a + "' needs a value");
        values_[a] = argv[++i];
      }
    } else {
      if (inline_value) throw UsageError("flag '--" + a + "' takes no value");
      values_[a] = "1";
    }
  }
}

std::string Args::Get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

std::string Args::Require(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) throw UsageError("missing required flag '--" + name + "'");
  return it->second;
}

std::string Args::OutputPath(const std::string& name, const std::string& fallback) const {
  const std::string value = fallback.empty() || Has(name) ? Require(name) : fallback;
  if (value.empty()) throw UsageError("flag '--" + name + "' wants a path to write, got ''");
  return value;
}

double Args::GetDouble(const std::string& name, double fallback) const {
  if (!Has(name)) return fallback;
  const std::string s = Get(name);
  try {
    size_t pos = 0;
    const double v = std::stod(s, &pos);
    if (pos != s.size() || !std::isfinite(v)) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw UsageError("flag '--" + name + "' wants a number, got '" + s + "'");
  }
}

long long Args::GetInt(const std::string& name, long long fallback) const {
  if (!Has(name)) return fallback;
  const std::string s = Get(name);
  try {
    size_t pos = 0;
    const long long v = std::stoll(s, &pos);
    if (pos != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw UsageError("flag '--" + name + "' wants an integer, got '" + s + "'");
  }
}

void PrintHelp(const Command& cmd) {
  std::cout << "vif " << cmd.name << ": " << cmd.summary << "\n\n" << cmd.usage << "\n";
  if (!cmd.flags.empty()) {
    std::cout << "\nFlags:\n";
    for (const auto& f : cmd.flags) {
      std::string lhs = "  --" + f.name + (f.takes_value ? " VALUE" : "");
      if (lhs.size() < 24) lhs.resize(24, ' ');
      std::cout << lhs << " " << f.help << "\n";
    }
    std::cout << "  --help                 this text\n";
  }
}

int Dispatch(const Command& cmd, const std::vector<std::string>& argv) {
  try {
    const Args args(argv, cmd.flags);
    if (args.help()) {
      PrintHelp(cmd);
      return kExitOk;
    }
    return cmd.run(args);
  } catch (const UsageError& e) {
    std::cerr << "vif " << cmd.name << ": " << e.what() << "\n(see 'vif " << cmd.name << " --help')\n";
    return kExitUsage;
  } catch (const InputError& e) {
    std::cerr << "vif " << cmd.name << ": error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const EstimatorError& e) {
    std::cerr << "vif " << cmd.name << ": error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const InternalError& e) {
    std::cerr << "vif " << cmd.name << ": internal error: " << e.what()
              << "\n(a bug in vif, not in the input: please report it with the command line)\n";
    return kExitInternal;
  } catch (const std::exception& e) {
    std::cerr << "vif " << cmd.name << ": error: " << e.what() << "\n";
    return kExitBadInput;
  }
}

bool StderrIsTty() { return isatty(fileno(stderr)) != 0; }

}  // namespace vif::cli
