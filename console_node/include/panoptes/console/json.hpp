#pragma once
// JSON in and out of the console: protobuf's JSON mapping of the messages
// in idl/panoptes/console.proto (field names as in the .proto, every field
// written, 64-bit integers as strings).
#include <string>
#include <string_view>

#include <google/protobuf/message.h>

namespace panoptes::console {

std::string toJson(const google::protobuf::Message& m);
// "" when `json` parsed into `out`, else what is wrong (unknown fields are refused).
std::string fromJson(std::string_view json, google::protobuf::Message* out);

}  // namespace panoptes::console
