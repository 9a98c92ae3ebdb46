#pragma once
// Loading the deployment file (protobuf text format) and checking it once,
// at start. Every error names the file, line, column and field.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include "panoptes/config/scenario.pb.h"
#include "panoptes/config/site.pb.h"

namespace panoptes::config {

using ParseInfoTree = google::protobuf::TextFormat::ParseInfoTree;

// One problem in a config file. line and column are 1-based; 0 when the
// place is unknown (a field that is missing altogether).
struct Diagnostic {
  std::string file;
  int line = 0;
  int column = 0;
  std::string field;    // path of the field, "cameras[1].calibration.intrinsics.fx"
  std::string message;
  std::string str() const;  // "site.pbtxt:12:5: cameras[1].id: duplicate camera id 'cam2'"
};

// Where each field of a parsed message stands in its file.
class Locations {
 public:
  Locations() = default;
  Locations(std::string file, const ParseInfoTree* tree,
            const google::protobuf::Message* root)
      : file_(std::move(file)), tree_(tree), root_(root) {}
  // `path` like "cameras[1].calibration.intrinsics.fx". The location is the
  // deepest part of the path that was written in the file.
  Diagnostic at(std::string_view path, std::string message) const;
  // The same for a sub-message: prefix is prepended to every path.
  Locations nested(std::string_view path) const;
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::string prefix_;
  const ParseInfoTree* tree_ = nullptr;
  const google::protobuf::Message* root_ = nullptr;
};

class Diagnostics {
 public:
  void add(Diagnostic d) { items_.push_back(std::move(d)); }
  bool empty() const { return items_.empty(); }
  const std::vector<Diagnostic>& items() const { return items_; }
  std::string str() const;  // one per line

 private:
  std::vector<Diagnostic> items_;
};

// Parses `text` (from `file`, for messages) into `out`. Syntax errors,
// unknown fields and wrong types are reported with their place. If `where`
// is given, it is filled so that semantic checks can name places; it must
// outlive the Locations made from it.
bool parseTextProto(std::string_view text, const std::string& file, google::protobuf::Message* out,
                    Diagnostics* errors, ParseInfoTree* where = nullptr);

// Semantic checks: unique camera ids, sane calibration, polygons with at
// least 3 points, rules that name existing zones, ... Appends to `errors`.
void checkSite(const Site& site, const Locations& where, Diagnostics* errors);
// The part of checkSite about the alarm rules, the one place they are
// checked: zones, tripwires and rules (ids, polygons, references to zones,
// tripwires and cameras, each kind's settings). alarm::Engine::create runs
// it on the site it is given.
void checkAlarmRules(const Site& site, const Locations& where, Diagnostics* errors);
// 127.0.0.0/8, ::1 or "localhost": where a console may listen without a login.
bool isLoopbackAddress(const std::string& address);

// A site file as loaded: the message and the folder relative paths in it
// are resolved against.
struct LoadedSite {
  Site site;
  std::filesystem::path file;
  std::filesystem::path dir;
  // `p` resolved against the site file's folder (absolute paths unchanged).
  std::filesystem::path resolve(const std::string& p) const;
};

struct LoadResult {
  std::optional<LoadedSite> site;
  Diagnostics errors;
  bool ok() const { return site.has_value(); }
};

// Reads, parses and checks a site file. The file may hold a Site or a
// Scenario (whose `site` is taken).
LoadResult loadSite(const std::filesystem::path& file);
LoadResult parseSite(std::string_view text, const std::string& file_name,
                     const std::filesystem::path& dir = {});
// loadSite, throwing std::runtime_error with every diagnostic in its message.
LoadedSite loadSiteOrThrow(const std::filesystem::path& file);

// Reads a whole text file; nullopt (and a diagnostic) when it cannot be read.
std::optional<std::string> readFile(const std::filesystem::path& file, Diagnostics* errors);

// A secret named in the site (a password, a token, an HMAC key): the one
// line of `file`, its final newline not part of it. nullopt and `*error`
// ("cannot read '<file>'", "'<file>' is empty", ...) when it is not such a
// file; `*warning` set when others than its owner may read it.
std::optional<std::string> readSecretFile(const std::filesystem::path& file, std::string* error, std::string* warning);

const Camera* findCamera(const Site& site, std::string_view id);
// The site's tracker defaults with the camera's own settings merged over.
TrackerConfig trackerFor(const Site& site, const Camera& camera);

}  // namespace panoptes::config
