#pragma once
// The bus's payload types in topic order (bus::Topic), for the harnesses:
// forTopic(t, f) calls f with a default-constructed message of t's type.
#include <utility>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/topics.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::fuzz {

constexpr int kTopics = 6;  // Frames .. AlarmAcks

template <class F>
void forTopic(int topic, F&& f) {
  switch (static_cast<bus::Topic>(topic % kTopics)) {
    case bus::Topic::Frames: { msg::Frame m; f(m); break; }
    case bus::Topic::Tracks2D: { msg::Tracks2D m; f(m); break; }
    case bus::Topic::Targets3D: { msg::Targets3D m; f(m); break; }
    case bus::Topic::Alarms: { msg::Alarm m; f(m); break; }
    case bus::Topic::Status: { msg::NodeStatus m; f(m); break; }
    case bus::Topic::AlarmAcks: { msg::AlarmAck m; f(m); break; }
  }
}

}  // namespace panoptes::fuzz
