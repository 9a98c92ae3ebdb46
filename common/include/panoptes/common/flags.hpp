#pragma once
// A small command-line parser: --name value, --name=value, boolean --flag,
// positional arguments, and a generated --help.

#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace panoptes {

class Flags {
 public:
  Flags(std::string program, std::string summary);

  // An option taking a value (`value_name` is shown in --help).
  Flags& option(const std::string& name, const std::string& value_name, const std::string& help,
                std::optional<std::string> default_value = std::nullopt);
  // A boolean flag.
  Flags& flag(const std::string& name, const std::string& help);
  // Describes positional arguments in --help ("TOPIC").
  Flags& positionalHelp(const std::string& usage);

  enum class Outcome { Ok, Help, Error };
  // On Help, the help text was written to `out`; on Error, a message naming
  // the argument and a hint were written to `err`.
  Outcome parse(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

  bool isSet(std::string_view name) const;    // given on the command line
  std::string get(std::string_view name) const;  // value or default ("" if none)
  std::optional<double> getDouble(std::string_view name, std::ostream& err) const;
  std::optional<long long> getInt(std::string_view name, std::ostream& err) const;
  const std::vector<std::string>& positional() const { return positional_; }
  std::string help() const;
  const std::string& program() const { return program_; }

 private:
  struct Spec {
    std::string value_name;  // empty: boolean flag
    std::string help;
    std::optional<std::string> default_value;
  };
  std::string program_;
  std::string summary_;
  std::string positional_usage_;
  std::vector<std::string> order_;
  std::map<std::string, Spec, std::less<>> specs_;
  std::map<std::string, std::string, std::less<>> values_;
  std::vector<std::string> positional_;
};

}  // namespace panoptes
