// Rolling upgrades, in memory (issue 13 item 5): every message the nodes
// put on the bus or in a file, as the next release would write it (the
// committed .proto plus added fields, tests/support/newer_schema.hpp), read
// by this build; and this build's messages read by the next release. The
// same over the bus between real processes: tests/e2e/upgrade_test.cpp.
#include <filesystem>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/alarm_state.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/recording.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/recording.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"
#include "support/newer_schema.hpp"

namespace panoptes {
namespace {

namespace pb = google::protobuf;
namespace fs = std::filesystem;

// What is written to the bus (every topic's type) and to files (the
// recording, the alarm node's state).
std::vector<const pb::Descriptor*> roots() {
  return {msg::Frame::descriptor(),       msg::Tracks2D::descriptor(),     msg::Targets3D::descriptor(),
          msg::Alarm::descriptor(),       msg::AlarmAck::descriptor(),     msg::NodeStatus::descriptor(),
          msg::RecordedFrame::descriptor(), msg::AlarmNodeState::descriptor()};
}

// Every message type of those files, nested ones and map entries aside.
std::vector<const pb::Descriptor*> allTypes() {
  std::vector<const pb::Descriptor*> out;
  std::set<const pb::FileDescriptor*> files;
  std::function<void(const pb::FileDescriptor*)> walk = [&](const pb::FileDescriptor* f) {
    if (!files.insert(f).second) return;
    for (int i = 0; i < f->dependency_count(); ++i) walk(f->dependency(i));
    for (int i = 0; i < f->message_type_count(); ++i) out.push_back(f->message_type(i));
  };
  for (const auto* r : roots()) walk(r->file());
  return out;
}

// `m` with every field set (the first of each oneof), two elements in each
// repeated field and map, nested messages to depth 3: values that differ
// by field, so that a field read in the place of another shows.
void fillAll(pb::Message* m, int depth = 0) {
  const auto* d = m->GetDescriptor();
  const auto* r = m->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    if (f->containing_oneof() != nullptr && f->index_in_oneof() != 0) continue;
    const int n = f->number();
    const int count = f->is_repeated() ? 2 : 1;
    for (int k = 0; k < count; ++k) {
      const int v = n * 10 + k + 1;
      using C = pb::FieldDescriptor;
      switch (f->cpp_type()) {
        case C::CPPTYPE_INT32: f->is_repeated() ? r->AddInt32(m, f, -v) : r->SetInt32(m, f, -v); break;
        case C::CPPTYPE_INT64: f->is_repeated() ? r->AddInt64(m, f, -v * 1000003LL) : r->SetInt64(m, f, -v * 1000003LL); break;
        case C::CPPTYPE_UINT32: f->is_repeated() ? r->AddUInt32(m, f, static_cast<std::uint32_t>(v)) : r->SetUInt32(m, f, static_cast<std::uint32_t>(v)); break;
        case C::CPPTYPE_UINT64: f->is_repeated() ? r->AddUInt64(m, f, static_cast<std::uint64_t>(v) << 33) : r->SetUInt64(m, f, static_cast<std::uint64_t>(v) << 33); break;
        case C::CPPTYPE_DOUBLE: f->is_repeated() ? r->AddDouble(m, f, v + 0.25) : r->SetDouble(m, f, v + 0.25); break;
        case C::CPPTYPE_FLOAT: f->is_repeated() ? r->AddFloat(m, f, static_cast<float>(v) + 0.5f) : r->SetFloat(m, f, static_cast<float>(v) + 0.5f); break;
        case C::CPPTYPE_BOOL: f->is_repeated() ? r->AddBool(m, f, true) : r->SetBool(m, f, true); break;
        case C::CPPTYPE_ENUM: {
          const auto* e = f->enum_type()->value(f->enum_type()->value_count() - 1);
          f->is_repeated() ? r->AddEnum(m, f, e) : r->SetEnum(m, f, e);
          break;
        }
        case C::CPPTYPE_STRING: {
          const std::string s = "s" + std::to_string(v);
          f->is_repeated() ? r->AddString(m, f, s) : r->SetString(m, f, s);
          break;
        }
        case C::CPPTYPE_MESSAGE:
          if (depth < 3) fillAll(f->is_repeated() ? r->AddMessage(m, f) : r->MutableMessage(m, f), depth + 1);
          break;
      }
    }
  }
}

std::unique_ptr<pb::Message> newOf(const pb::Descriptor* d) {
  return std::unique_ptr<pb::Message>(pb::MessageFactory::generated_factory()->GetPrototype(d)->New());
}

TEST(SchemaUpgrade, ThisBuildReadsEveryMessageOfTheNextRelease) {
  testing::NewerSchema newer(roots());
  const auto types = allTypes();
  ASSERT_GE(types.size(), 15u);
  for (const auto* d : types) {
    SCOPED_TRACE(d->full_name());
    auto original = newOf(d);
    fillAll(original.get());
    const std::string older = testing::NewerSchema::serialize(*original);
    std::string why;
    const std::string next = newer.upgrade(d->full_name(), older, &why);
    ASSERT_FALSE(next.empty()) << why;
    ASSERT_GT(next.size(), older.size());

    // This build parses it; what it knows is what was sent, the rest kept
    // as unknown fields (a node that stores or forwards it loses nothing).
    auto read = newOf(d);
    ASSERT_TRUE(read->ParseFromString(next));
    EXPECT_FALSE(read->GetReflection()->GetUnknownFields(*read).empty());
    EXPECT_EQ(read->SerializeAsString().size(), next.size());
    auto known = newOf(d);
    known->CopyFrom(*read);
    known->DiscardUnknownFields();
    EXPECT_EQ(testing::NewerSchema::serialize(*known), older) << "a known field was misread";
  }
}

TEST(SchemaUpgrade, TheNextReleaseReadsEveryMessageOfThisBuild) {
  testing::NewerSchema newer(roots());
  for (const auto* d : allTypes()) {
    SCOPED_TRACE(d->full_name());
    auto original = newOf(d);
    fillAll(original.get());
    EXPECT_EQ(newer.readOlder(d->full_name(), testing::NewerSchema::serialize(*original)), "");
  }
  // The check can fail: bytes with the added fields are not an older node's.
  auto status = newOf(msg::NodeStatus::descriptor());
  fillAll(status.get());
  const std::string next = newer.upgrade("panoptes.msg.NodeStatus", status->SerializeAsString());
  EXPECT_NE(newer.readOlder("panoptes.msg.NodeStatus", next), "");
}

// The bus's checks of each topic take what a newer node sends of a real
// message: the added fields do not make a good payload bad.
TEST(SchemaUpgrade, PayloadChecksPassTheNextReleasesMessages) {
  testing::NewerSchema newer(roots());
  msg::Frame frame;
  frame.set_camera_id("cam1");
  frame.set_seq(3);
  frame.set_capture_time_ns(1'700'000'000'000'000'000);
  frame.set_width(8);
  frame.set_height(4);
  frame.set_encoding(msg::BGR8);
  frame.set_data(std::string(8 * 4 * 3, '\x20'));
  msg::Tracks2D tracks;
  tracks.set_camera_id("cam1");
  tracks.set_width(640);
  tracks.set_height(480);
  auto* t = tracks.add_tracks();
  t->set_id(4);
  t->mutable_box()->set_x(10);
  t->mutable_box()->set_y(20);
  t->mutable_box()->set_w(30);
  t->mutable_box()->set_h(60);
  t->set_state(msg::CONFIRMED);
  msg::NodeStatus status;
  status.set_node_id("tracker-cam1");
  status.set_role("tracker");
  (*status.mutable_metrics())["frames.dropped"] = 2;
  status.add_topics()->set_topic("panoptes/frames");
  for (const pb::Message* m : std::initializer_list<const pb::Message*>{&frame, &tracks, &status}) {
    SCOPED_TRACE(m->GetDescriptor()->full_name());
    ASSERT_EQ(bus::checkPayload(*m), "");
    const std::string next = newer.upgrade(m->GetDescriptor()->full_name(), m->SerializeAsString());
    auto read = newOf(m->GetDescriptor());
    ASSERT_TRUE(read->ParseFromString(next));
    EXPECT_EQ(bus::checkPayload(*read), "");
  }
}

// A recording written by the next release is read by this build's reader
// (the record framing is unchanged, the frames carry fields it does not
// know), and one written by this build is read by the next release.
TEST(SchemaUpgrade, RecordingsGoBothWays) {
  testing::NewerSchema newer(roots());
  const fs::path dir = fs::temp_directory_path() / ("panoptes-upgrade-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::vector<std::string> sent;  // this build's bytes of each frame
  std::string error;
  {
    auto w = RecordingWriter::create(dir / "next.rec", "cam1", &error);
    ASSERT_TRUE(w) << error;
    for (int i = 0; i < 5; ++i) {
      auto f = newOf(msg::RecordedFrame::descriptor());
      fillAll(f.get());
      auto& frame = static_cast<msg::RecordedFrame&>(*f);
      frame.mutable_frame()->set_seq(static_cast<std::uint64_t>(i + 1));
      sent.push_back(testing::NewerSchema::serialize(frame));
      // What the next release writes: its frame, through the same framing.
      msg::RecordedFrame as_written;
      ASSERT_TRUE(as_written.ParseFromString(newer.upgrade("panoptes.msg.RecordedFrame", sent.back())));
      ASSERT_TRUE(w->append(as_written, &error)) << error;
    }
  }
  auto r = RecordingReader::open(dir / "next.rec", &error);
  ASSERT_TRUE(r) << error;
  std::size_t n = 0;
  while (auto f = r->next()) {
    ASSERT_LT(n, sent.size());
    EXPECT_FALSE(f->GetReflection()->GetUnknownFields(*f).empty());
    f->DiscardUnknownFields();
    EXPECT_EQ(testing::NewerSchema::serialize(*f), sent[n]) << "record " << n;
    ++n;
  }
  EXPECT_EQ(n, sent.size());
  EXPECT_EQ(r->stats().corrupt, 0u);
  EXPECT_EQ(r->problems(), "");

  // This build's file, read record by record by the next release.
  {
    auto w = RecordingWriter::create(dir / "this.rec", "cam1", &error);
    ASSERT_TRUE(w) << error;
    for (const auto& bytes : sent) {
      msg::RecordedFrame f;
      ASSERT_TRUE(f.ParseFromString(bytes));
      ASSERT_TRUE(w->append(f, &error)) << error;
    }
  }
  r = RecordingReader::open(dir / "this.rec", &error);
  ASSERT_TRUE(r) << error;
  n = 0;
  while (auto f = r->next()) {
    EXPECT_EQ(newer.readOlder("panoptes.msg.RecordedFrame", f->SerializeAsString()), "") << "record " << n;
    ++n;
  }
  EXPECT_EQ(n, sent.size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace panoptes
