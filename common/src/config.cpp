// Parsing of text-format config files, with places for every error.
#include "panoptes/common/config.hpp"

#include <cctype>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

namespace panoptes::config {

namespace pb = google::protobuf;

std::string Diagnostic::str() const {
  std::ostringstream o;
  o << (file.empty() ? "<config>" : file);
  if (line > 0) o << ':' << line << ':' << column;
  o << ": ";
  if (!field.empty()) o << field << ": ";
  o << message;
  return o.str();
}

std::string Diagnostics::str() const {
  std::string out;
  for (const auto& d : items_) {
    out += d.str();
    out += '\n';
  }
  return out;
}

namespace {

// One step of a field path: name and index (-1 when not repeated / none).
struct PathStep {
  std::string name;
  int index = -1;
};

std::vector<PathStep> splitPath(std::string_view path) {
  std::vector<PathStep> steps;
  std::size_t i = 0;
  while (i < path.size()) {
    std::size_t end = path.find('.', i);
    if (end == std::string_view::npos) end = path.size();
    std::string_view part = path.substr(i, end - i);
    PathStep step;
    const std::size_t br = part.find('[');
    if (br != std::string_view::npos) {
      step.name = std::string(part.substr(0, br));
      step.index = std::atoi(std::string(part.substr(br + 1)).c_str());
    } else {
      step.name = std::string(part);
    }
    if (!step.name.empty()) steps.push_back(std::move(step));
    i = end + 1;
  }
  return steps;
}

// The name of the field being written at (line, column), read from the
// text: the last identifier followed by ':' or '{' at or before the place.
std::string fieldAt(std::string_view text, int line0, int col0) {
  // Collect the text up to the error position.
  int line = 0;
  std::size_t pos = 0;
  while (line < line0 && pos < text.size()) {
    if (text[pos] == '\n') ++line;
    ++pos;
  }
  const std::size_t end = std::min(text.size(), pos + static_cast<std::size_t>(std::max(col0, 0)) + 1);
  std::string_view before = text.substr(0, end);
  // Walk back to the nearest "name:" or "name {".
  for (std::size_t k = before.size(); k-- > 0;) {
    const char c = before[k];
    if (c != ':' && c != '{') continue;
    std::size_t e = k;
    while (e > 0 && std::isspace(static_cast<unsigned char>(before[e - 1]))) --e;
    std::size_t b = e;
    while (b > 0 && (std::isalnum(static_cast<unsigned char>(before[b - 1])) || before[b - 1] == '_')) --b;
    if (b < e) return std::string(before.substr(b, e - b));
  }
  return {};
}

class Collector : public pb::io::ErrorCollector {
 public:
  Collector(std::string file, std::string_view text, Diagnostics* out)
      : file_(std::move(file)), text_(text), out_(out) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    add(line, column, message, "");
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    // Protobuf warns, for example, on deprecated fields; keep it visible.
    add(line, column, message, "warning: ");
    ++warnings_;
  }
  int warnings() const { return warnings_; }

 private:
  void add(int line, int column, const std::string& message, std::string_view prefix) {
    Diagnostic d;
    d.file = file_;
    d.line = line >= 0 ? line + 1 : 0;
    d.column = column >= 0 ? column + 1 : 0;
    // Name the field: protobuf names it for unknown fields; otherwise read it
    // off the text at the place of the error.
    static constexpr std::string_view kNoField = "has no field named \"";
    if (auto p = message.find(kNoField); p != std::string::npos) {
      auto b = p + kNoField.size();
      d.field = message.substr(b, message.find('"', b) - b);
    } else if (line >= 0) {
      d.field = fieldAt(text_, line, column);
    }
    d.message = std::string(prefix) + message;
    if (out_) out_->add(std::move(d));
  }
  std::string file_;
  std::string_view text_;
  Diagnostics* out_;
  int warnings_ = 0;
};

}  // namespace

Diagnostic Locations::at(std::string_view path, std::string message) const {
  Diagnostic d;
  d.file = file_;
  d.field = prefix_ + std::string(path);
  d.message = std::move(message);
  if (!tree_ || !root_) return d;
  const pb::Descriptor* desc = root_->GetDescriptor();
  const ParseInfoTree* tree = tree_;
  for (const PathStep& step : splitPath(d.field)) {
    if (!desc || !tree) break;
    const pb::FieldDescriptor* f = desc->FindFieldByName(step.name);
    if (!f) break;
    const int index = f->is_repeated() ? std::max(step.index, 0) : -1;
    const pb::TextFormat::ParseLocation loc = tree->GetLocation(f, index);
    if (loc.line < 0) break;
    d.line = loc.line + 1;
    d.column = loc.column + 1;
    if (f->type() != pb::FieldDescriptor::TYPE_MESSAGE) break;
    tree = tree->GetTreeForNested(f, index);
    desc = f->message_type();
  }
  return d;
}

Locations Locations::nested(std::string_view path) const {
  Locations l = *this;
  l.prefix_ = prefix_ + std::string(path) + ".";
  return l;
}

bool parseTextProto(std::string_view text, const std::string& file, pb::Message* out,
                    Diagnostics* errors, ParseInfoTree* where) {
  Collector collector(file, text, errors);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  if (where) parser.WriteLocationsTo(where);
  // Unknown fields are errors: a misspelt option must not be silently ignored.
  parser.AllowUnknownField(false);
  parser.AllowUnknownExtension(false);
  return parser.ParseFromString(std::string(text), out);
}

std::optional<std::string> readFile(const std::filesystem::path& file, Diagnostics* errors) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    if (errors) errors->add({file.string(), 0, 0, "", "file does not exist"});
    return std::nullopt;
  }
  if (std::filesystem::is_directory(file, ec)) {
    if (errors) errors->add({file.string(), 0, 0, "", "is a directory, not a config file"});
    return std::nullopt;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    if (errors) errors->add({file.string(), 0, 0, "", "cannot be opened for reading"});
    return std::nullopt;
  }
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) {
    if (errors) errors->add({file.string(), 0, 0, "", "read error"});
    return std::nullopt;
  }
  return s.str();
}

std::optional<std::string> readSecretFile(const std::filesystem::path& file, std::string* error, std::string* warning) {
  const std::string name = "'" + file.string() + "'";
  std::error_code ec;
  const auto st = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::is_regular_file(st)) {
    *error = "cannot read " + name + (ec ? ": " + ec.message() : ": not a file");
    return std::nullopt;
  }
  if (std::filesystem::file_size(file, ec) > 4096) {
    *error = name + " is larger than a secret (4 KiB at most)";
    return std::nullopt;
  }
  std::ifstream in(file, std::ios::binary);
  std::string text;
  try {  // a read error throws from the iterator, whatever the exception mask
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  } catch (const std::ios_base::failure&) {
    in.setstate(std::ios::badbit);
  }
  if (!in.good() && !in.eof()) {
    *error = "cannot read " + name;
    return std::nullopt;
  }
  if (!text.empty() && text.back() == '\n') text.pop_back();
  if (!text.empty() && text.back() == '\r') text.pop_back();
  if (text.empty()) {
    *error = name + " is empty";
    return std::nullopt;
  }
  for (const char c : text)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      *error = name + " holds more than one line or a control character";
      return std::nullopt;
    }
  using std::filesystem::perms;
  if ((st.permissions() & (perms::group_read | perms::others_read)) != perms::none)
    *warning = name + " may be read by other users than its owner (chmod 600 it)";
  return text;
}

std::filesystem::path LoadedSite::resolve(const std::string& p) const {
  std::filesystem::path path(p);
  if (path.empty() || path.is_absolute() || dir.empty()) return path;
  return dir / path;
}

namespace {

bool looksLikeScenario(std::string_view text) {
  // A Scenario holds its site in a `site { ... }` block at top level; a Site
  // never has a field called site.
  std::istringstream in{std::string(text)};
  std::string line;
  while (std::getline(in, line)) {
    std::size_t i = line.find_first_not_of(" \t");
    if (i == std::string::npos || line[i] == '#') continue;
    if (line.compare(i, 4, "site") == 0) {
      std::size_t j = line.find_first_not_of(" \t", i + 4);
      if (j != std::string::npos && (line[j] == '{' || line[j] == ':')) return true;
    }
  }
  return false;
}

}  // namespace

LoadResult parseSite(std::string_view text, const std::string& file_name,
                     const std::filesystem::path& dir) {
  LoadResult result;
  ParseInfoTree tree;
  LoadedSite loaded;
  loaded.file = file_name;
  loaded.dir = dir;
  if (looksLikeScenario(text)) {
    Scenario scenario;
    if (!parseTextProto(text, file_name, &scenario, &result.errors, &tree)) return result;
    loaded.site = scenario.site();
    // A scenario used as a site: every camera without a source renders the
    // scenario live.
    for (auto& cam : *loaded.site.mutable_cameras()) {
      if (cam.source_case() == Camera::SOURCE_NOT_SET) {
        auto* syn = cam.mutable_synthetic();
        syn->set_scenario(std::filesystem::path(file_name).filename().string());
        syn->set_scenario_camera(cam.id());
      }
    }
    checkSite(loaded.site, Locations(file_name, &tree, &scenario).nested("site"), &result.errors);
  } else {
    if (!parseTextProto(text, file_name, &loaded.site, &result.errors, &tree)) return result;
    checkSite(loaded.site, Locations(file_name, &tree, &loaded.site), &result.errors);
  }
  if (result.errors.empty()) result.site = std::move(loaded);
  return result;
}

LoadResult loadSite(const std::filesystem::path& file) {
  LoadResult result;
  auto text = readFile(file, &result.errors);
  if (!text) return result;
  std::error_code ec;
  auto abs = std::filesystem::absolute(file, ec);
  return parseSite(*text, file.string(), (ec ? file : abs).parent_path());
}

LoadedSite loadSiteOrThrow(const std::filesystem::path& file) {
  LoadResult r = loadSite(file);
  if (!r.ok()) {
    std::string msg = r.errors.str();
    if (!msg.empty() && msg.back() == '\n') msg.pop_back();
    throw std::runtime_error(msg);
  }
  return std::move(*r.site);
}

const Camera* findCamera(const Site& site, std::string_view id) {
  for (const auto& c : site.cameras())
    if (c.id() == id) return &c;
  return nullptr;
}

TrackerConfig trackerFor(const Site& site, const Camera& camera) {
  TrackerConfig merged = site.tracker();
  // Repeated fields of the camera replace the site's instead of appending.
  if (camera.tracker().ignore_size() > 0) merged.clear_ignore();
  if (camera.tracker().template_images_size() > 0) merged.clear_template_images();
  merged.MergeFrom(camera.tracker());
  return merged;
}

}  // namespace panoptes::config
