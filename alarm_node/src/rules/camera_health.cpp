// camera_health: a camera (the rule's, or every camera of the site; the
// engine passes only the site's cameras seen) not seen for timeout_s or longer; a camera never seen
// counts from the first step. CLEARED when it is seen again.
#include <set>

#include "rules/rule.hpp"

namespace panoptes::alarm {
namespace {

class CameraHealth final : public Rule {
 public:
  CameraHealth(RuleParts parts, std::vector<std::string> site_cameras)
      : Rule(std::move(parts)), site_cameras_(std::move(site_cameras)), timeout_(fromSeconds(config_.timeout_s())) {}

 private:
  Keeps keeps() const override { return Keeps::Named; }
  bool watches(const std::string& cam) const override { return config_.camera().empty() || cam == config_.camera(); }
  // A restored alarm's camera has been silent since its silence began (the
  // last message's time less the silence it reported), until it is seen.
  void restoreNamed(const std::string& cam, const Alarm& a) override {
    silent_since_[cam] = a.time_ns - fromSeconds(a.evidence.value);
  }

  std::vector<Alarm> evaluate(const StepInput& in) override {
    std::vector<Alarm> out;
    if (!config_.camera().empty()) {
      if (auto a = check(in, config_.camera())) out.push_back(std::move(*a));
      return out;
    }
    std::set<std::string> all(site_cameras_.begin(), site_cameras_.end());
    for (const auto& [cam, last] : in.camera_last_seen) all.insert(cam);
    for (const auto& [cam, c] : named_)
      if (c.alarm) all.insert(cam);  // a restored alarm of a camera no longer in the site ends here
    for (const std::string& cam : all) {
      if (auto a = check(in, cam)) out.push_back(std::move(*a));
    }
    return out;
  }

  std::optional<Alarm> check(const StepInput& in, const std::string& cam) {
    const auto seen = in.camera_last_seen.find(cam);
    const auto restored = silent_since_.find(cam);
    const Nanos last = seen != in.camera_last_seen.end() ? seen->second
                       : restored != silent_since_.end() ? restored->second
                                                         : in.first_step_ns;
    const Nanos silence = in.t - last;
    return life_.advance(named_[cam], {0, &cam}, silence >= timeout_, false, in.t, "camera seen again",
                         [] { return true; }, [&](Alarm& a) {
                           a.evidence.cameras.assign(1, cam);
                           a.evidence.value = toSeconds(silence);
                           a.evidence.threshold = config_.timeout_s();
                           a.message = "camera " + cam + " silent for " + oneDecimal(toSeconds(silence)) +
                                       " s (limit " + oneDecimal(config_.timeout_s()) + " s)";
                         });
  }

  std::vector<std::string> site_cameras_;
  Nanos timeout_;
  std::map<std::string, Nanos> silent_since_;  // restored alarms' cameras, until seen
};

}  // namespace

std::unique_ptr<Rule> cameraHealthRule(RuleParts parts, std::vector<std::string> site_cameras) {
  return std::make_unique<CameraHealth>(std::move(parts), std::move(site_cameras));
}

}  // namespace panoptes::alarm
