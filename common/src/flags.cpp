#include "panoptes/common/flags.hpp"

#include <charconv>
#include <cstdlib>
#include <sstream>

namespace panoptes {

Flags::Flags(std::string program, std::string summary) : program_(std::move(program)), summary_(std::move(summary)) {
  flag("help", "show this help and exit");
}

Flags& Flags::option(const std::string& name, const std::string& value_name, const std::string& help,
                     std::optional<std::string> default_value) {
  if (!specs_.count(name)) order_.push_back(name);
  specs_[name] = Spec{value_name.empty() ? "VALUE" : value_name, help, std::move(default_value)};
  return *this;
}

Flags& Flags::flag(const std::string& name, const std::string& help) {
  if (!specs_.count(name)) order_.push_back(name);
  specs_[name] = Spec{"", help, std::nullopt};
  return *this;
}

Flags& Flags::positionalHelp(const std::string& usage) {
  positional_usage_ = usage;
  return *this;
}

Flags::Outcome Flags::parse(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  values_.clear();
  positional_.clear();
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--") {
      for (++i; i < argc; ++i) positional_.emplace_back(argv[i]);
      break;
    }
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    bool has_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    auto it = specs_.find(name);
    if (it == specs_.end()) {
      err << program_ << ": unknown option --" << name << " (see --help)\n";
      return Outcome::Error;
    }
    if (it->second.value_name.empty()) {
      if (has_value) {
        err << program_ << ": --" << name << " takes no value\n";
        return Outcome::Error;
      }
      values_[name] = "1";
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argc) {
        err << program_ << ": --" << name << " needs a value (" << it->second.value_name << ")\n";
        return Outcome::Error;
      }
      value = argv[++i];
    }
    values_[name] = value;
  }
  if (isSet("help")) {
    out << help();
    return Outcome::Help;
  }
  return Outcome::Ok;
}

bool Flags::isSet(std::string_view name) const { return values_.find(name) != values_.end(); }

std::string Flags::get(std::string_view name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  if (auto it = specs_.find(name); it != specs_.end() && it->second.default_value) return *it->second.default_value;
  return {};
}

std::optional<double> Flags::getDouble(std::string_view name, std::ostream& err) const {
  const std::string v = get(name);
  if (v.empty()) return std::nullopt;
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0') {
    err << program_ << ": --" << name << " wants a number, got '" << v << "'\n";
    return std::nullopt;
  }
  return d;
}

std::optional<long long> Flags::getInt(std::string_view name, std::ostream& err) const {
  const std::string v = get(name);
  if (v.empty()) return std::nullopt;
  long long n = 0;
  auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
  if (ec != std::errc() || p != v.data() + v.size()) {
    err << program_ << ": --" << name << " wants a whole number, got '" << v << "'\n";
    return std::nullopt;
  }
  return n;
}

std::string Flags::help() const {
  std::ostringstream o;
  o << "Usage: " << program_ << " [options]" << (positional_usage_.empty() ? "" : " " + positional_usage_) << "\n\n"
    << summary_ << "\n\nOptions:\n";
  for (const auto& name : order_) {
    const Spec& s = specs_.at(name);
    std::string left = "  --" + name + (s.value_name.empty() ? "" : " " + s.value_name);
    if (left.size() < 30) left.resize(30, ' ');
    else left += "\n" + std::string(30, ' ');
    o << left << s.help;
    if (s.default_value && !s.default_value->empty()) o << " (default: " << *s.default_value << ")";
    o << "\n";
  }
  return o.str();
}

}  // namespace panoptes
