// crowding: more than max_count targets in the zone (ZoneMembers'
// hysteresis); it ends at or below max_count * (1 - hysteresis). One
// alarm for the zone, UPDATED at once when the set of targets changes.
#include <algorithm>
#include <set>

#include "rules/zone_rule.hpp"

namespace panoptes::alarm {
namespace {

class Crowding final : public ZoneRule {
 public:
  using ZoneRule::ZoneRule;

 private:
  Keeps keeps() const override { return Keeps::NamedOnTargets; }
  bool watches(const std::string& name) const override { return name == life_.rule().place_id; }
  std::vector<Alarm> evaluate(const StepInput& in) override {
    const SlotTable& slots = in.slots;
    for (const std::size_t i : slots.present()) members_.update(i, slots[i].pos, in.t);
    std::vector<std::size_t> inside;
    for (std::size_t i = 0; i < slots.size(); ++i) {
      if (slots[i].used && !slots[i].gone && members_[i].inside) inside.push_back(i);
    }
    const std::string& zone = life_.rule().place_id;
    Cause& crowd = named_[zone];
    const double count = static_cast<double>(inside.size());
    const double limit = config_.max_count();
    const bool cond = crowd.condition ? count > limit * (1.0 - config_.hysteresis()) : count > limit;
    if (!cond && crowd.idle()) return {};
    std::vector<std::uint64_t> ids;
    for (const std::size_t i : inside) ids.push_back(slots[i].id);
    std::sort(ids.begin(), ids.end());
    const bool changed = crowd.alarm && ids != crowd.alarm->target_ids;
    auto change = life_.advance(crowd, {0, &zone}, cond, changed, in.t, "the crowd dispersed", [] { return true; },
                                [&](Alarm& a) {
                                  a.target_ids = ids;
                                  Vec3 mean;
                                  std::set<std::string> cams;
                                  for (const std::size_t i : inside) {
                                    mean.x += slots[i].position.x / count;
                                    mean.y += slots[i].position.y / count;
                                    mean.z += slots[i].position.z / count;
                                    cams.insert(slots[i].cameras.begin(), slots[i].cameras.end());
                                  }
                                  a.where = mean;
                                  a.evidence.cameras.assign(cams.begin(), cams.end());
                                  a.evidence.value = count;
                                  a.evidence.threshold = limit;
                                  a.message = std::to_string(ids.size()) + " targets in zone '" + zone +
                                              "' (limit " + std::to_string(config_.max_count()) + ")";
                                });
    std::vector<Alarm> out;
    if (change) out.push_back(std::move(*change));
    return out;
  }
};

}  // namespace

std::unique_ptr<Rule> crowdingRule(RuleParts parts, Polygon zone) {
  return std::make_unique<Crowding>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
