#pragma once
// A newer Panoptes schema, for the rolling-upgrade tests: the committed
// idl/panoptes/*.proto (the descriptors protoc compiled into this build)
// with fields added to every message type, in a descriptor pool of its own,
// read and written through protobuf's dynamic messages. What a node of the
// next release would send (`upgrade`: the same message with the added
// fields set at every level) and what it reads of an older node's payload
// (`readOlder`: the added fields missing, every known one intact).
//
// The added fields, one per wire type a new field could use: text (length-
// delimited), level (varint), weight (32-bit), samples (packed repeated
// doubles). Their numbers (9001-9004) are free in every message of idl/.
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/message.h>

namespace panoptes::testing {

class NewerSchema {
 public:
  static constexpr int kText = 9001, kLevel = 9002, kWeight = 9003, kSamples = 9004;
  static constexpr const char* kTextValue = "set by a newer node";

  // The newer form of every file the generated message `root` depends on
  // (with it, all of idl/panoptes/*.proto that the bus and the files use).
  explicit NewerSchema(const std::vector<const google::protobuf::Descriptor*>& roots) {
    for (const auto* r : roots) add(r->file());
  }

  // The newer type of an older type's full name ("panoptes.msg.Frame").
  const google::protobuf::Descriptor* type(std::string_view full_name) const {
    return pool_.FindMessageTypeByName(std::string(full_name));
  }

  // `older` (bytes of `full_name` as this build writes them) as a newer node
  // writes the same message: every message in it, nested ones included,
  // carries the added fields. "" with `why` when the bytes do not parse.
  std::string upgrade(std::string_view full_name, std::string_view older, std::string* why = nullptr) {
    auto m = parse(full_name, older, why);
    if (!m) return {};
    setAdded(m.get());
    return serialize(*m);
  }

  // Reads an older node's bytes with the newer schema: "" when they parse,
  // no added field is set at any level, and the newer message written again
  // is the older one's bytes field for field (nothing misread or lost);
  // else what is wrong.
  std::string readOlder(std::string_view full_name, std::string_view older) {
    std::string why;
    auto m = parse(full_name, older, &why);
    if (!m) return why;
    if (auto w = addedSet(*m, full_name); !w.empty()) return w;
    if (!m->GetReflection()->GetUnknownFields(*m).empty()) return std::string(full_name) + ": fields the newer schema does not know";
    // The older bytes, written deterministically by the generated class.
    const auto* old_type = google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(std::string(full_name));
    if (old_type == nullptr) return std::string(full_name) + ": no such generated type";
    std::unique_ptr<google::protobuf::Message> old(
        google::protobuf::MessageFactory::generated_factory()->GetPrototype(old_type)->New());
    if (!old->ParseFromArray(older.data(), static_cast<int>(older.size())))
      return std::string(full_name) + ": the older bytes do not parse as the older type";
    if (serialize(*old) != serialize(*m)) return std::string(full_name) + ": the newer reading differs from the older one";
    return {};
  }

  // Whether `m` (any message of this pool) or a message inside it carries
  // the added text field: "" when none does, else the path of the first.
  static std::string addedSet(const google::protobuf::Message& m, std::string_view path) {
    const auto* r = m.GetReflection();
    const auto* text = m.GetDescriptor()->FindFieldByNumber(kText);
    if (text != nullptr && r->HasField(m, text)) return std::string(path) + ": the added field is set";
    std::vector<const google::protobuf::FieldDescriptor*> fields;
    r->ListFields(m, &fields);
    for (const auto* f : fields) {
      if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) continue;
      const std::string sub = std::string(path) + "." + f->name();
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i)
          if (auto w = addedSet(r->GetRepeatedMessage(m, f, i), sub); !w.empty()) return w;
      } else if (auto w = addedSet(r->GetMessage(m, f), sub); !w.empty()) {
        return w;
      }
    }
    return {};
  }

  // The bytes of `m` with its map entries in key order, so that two
  // messages with equal content give equal bytes.
  static std::string serialize(const google::protobuf::Message& m) {
    std::string out;
    {
      google::protobuf::io::StringOutputStream stream(&out);
      google::protobuf::io::CodedOutputStream coded(&stream);
      coded.SetSerializationDeterministic(true);
      m.SerializeToCodedStream(&coded);
    }
    return out;
  }

 private:
  void add(const google::protobuf::FileDescriptor* file) {
    if (!done_.insert(file->name()).second) return;
    for (int i = 0; i < file->dependency_count(); ++i) add(file->dependency(i));
    google::protobuf::FileDescriptorProto proto;
    file->CopyTo(&proto);
    for (auto& m : *proto.mutable_message_type()) addFields(&m);
    if (pool_.BuildFile(proto) == nullptr) throw std::runtime_error("newer schema: cannot build " + file->name());
  }

  static void addFields(google::protobuf::DescriptorProto* m) {
    for (auto& nested : *m->mutable_nested_type()) addFields(&nested);
    if (m->options().map_entry()) return;  // a map's entry is key and value only
    using F = google::protobuf::FieldDescriptorProto;
    auto field = [&](const char* name, int number, F::Type type, F::Label label) {
      for (const auto& f : m->field())
        if (f.number() == number) throw std::runtime_error("newer schema: field " + std::to_string(number) + " is taken in " + m->name());
      auto* f = m->add_field();
      f->set_name(name);
      f->set_json_name(name);
      f->set_number(number);
      f->set_type(type);
      f->set_label(label);
    };
    field("upgrade_text", kText, F::TYPE_STRING, F::LABEL_OPTIONAL);
    field("upgrade_level", kLevel, F::TYPE_INT64, F::LABEL_OPTIONAL);
    field("upgrade_weight", kWeight, F::TYPE_FLOAT, F::LABEL_OPTIONAL);
    field("upgrade_samples", kSamples, F::TYPE_DOUBLE, F::LABEL_REPEATED);
  }

  std::unique_ptr<google::protobuf::Message> parse(std::string_view full_name, std::string_view bytes, std::string* why) {
    const auto* t = type(full_name);
    if (t == nullptr) {
      if (why) *why = std::string(full_name) + ": not in the newer schema";
      return nullptr;
    }
    std::unique_ptr<google::protobuf::Message> m(factory_.GetPrototype(t)->New());
    if (!m->ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
      if (why) *why = std::string(full_name) + ": " + std::to_string(bytes.size()) + " bytes that do not parse";
      return nullptr;
    }
    return m;
  }

  static void setAdded(google::protobuf::Message* m) {
    const auto* r = m->GetReflection();
    const auto* d = m->GetDescriptor();
    std::vector<const google::protobuf::FieldDescriptor*> fields;
    r->ListFields(*m, &fields);
    for (const auto* f : fields) {
      if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) continue;
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(*m, f); ++i) setAdded(r->MutableRepeatedMessage(m, f, i));
      } else {
        setAdded(r->MutableMessage(m, f));
      }
    }
    const auto* text = d->FindFieldByNumber(kText);
    if (text == nullptr) return;  // a map entry
    r->SetString(m, text, kTextValue);
    r->SetInt64(m, d->FindFieldByNumber(kLevel), 7);
    r->SetFloat(m, d->FindFieldByNumber(kWeight), 0.5f);
    for (double x : {1.5, -2.25}) r->AddDouble(m, d->FindFieldByNumber(kSamples), x);
  }

  google::protobuf::DescriptorPool pool_;
  google::protobuf::DynamicMessageFactory factory_{&pool_};
  std::set<std::string> done_;
};

}  // namespace panoptes::testing
