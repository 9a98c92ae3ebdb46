#include "panoptes/console/json.hpp"

#include <google/protobuf/util/json_util.h>

namespace panoptes::console {

std::string toJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(m, &out, o);
  if (!status.ok()) return "{}";  // only for a message that cannot be printed (invalid UTF-8 is replaced, not refused)
  return out;
}

std::string fromJson(std::string_view json, google::protobuf::Message* out) {
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(std::string(json), out, o);
  if (status.ok()) return {};
  const std::string why(status.message());
  return why.empty() ? std::string("not valid JSON") : why;
}

}  // namespace panoptes::console
