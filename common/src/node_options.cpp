// The flags: the DDS flags and participant options (public, the tools use
// them too) and the rest of the flags every node takes (node_setup.hpp).
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "node_setup.hpp"
#include "panoptes/common/dds_options.hpp"
#include "panoptes/common/logging.hpp"

namespace panoptes {

void addDdsFlags(Flags& flags) {
  flags.option("dds", "VENDOR", "DDS vendor: fastdds or cyclonedds (env PANOPTES_DDS; else the site's dds.vendor)")
      .option("domain", "ID", "DDS domain id 0..232 (env PANOPTES_DOMAIN; else the site's dds.domain_id)")
      .option("dds-profile", "FILE", "vendor XML profile (env PANOPTES_FASTDDS_PROFILE / PANOPTES_CYCLONEDDS_PROFILE; default: built-in loopback)")
      .option("partition", "NAME", "DDS partition isolating this site (env PANOPTES_PARTITION)");
}

bus::ParticipantOptions participantOptions(const Flags& flags, const config::LoadedSite* site, const std::string& identity) {
  bus::ParticipantOptions o;
  const config::DdsConfig dds = site ? site->site.dds() : config::DdsConfig();
  auto env = [](const char* n) -> std::string {
    const char* v = std::getenv(n);
    return v ? v : "";
  };
  // Vendor: flag, then environment, then site, then Cyclone DDS.
  if (flags.isSet("dds")) {
    auto v = bus::parseVendor(flags.get("dds"));
    if (!v) throw std::invalid_argument("--dds '" + flags.get("dds") + "' is not a DDS vendor (expected fastdds or cyclonedds)");
    o.vendor = *v;
  } else {
    auto site_vendor = bus::parseVendor(dds.vendor());
    o.vendor = bus::vendorFromEnv(site_vendor ? *site_vendor : bus::Vendor::CycloneDds);
  }
  std::string domain = flags.isSet("domain") ? flags.get("domain") : env("PANOPTES_DOMAIN");
  if (!domain.empty()) {
    char* end = nullptr;
    const long d = std::strtol(domain.c_str(), &end, 10);
    if (end == domain.c_str() || *end || d < 0 || d > 232)
      throw std::invalid_argument("DDS domain '" + domain + "' is not a number within 0..232");
    o.domain_id = static_cast<std::uint32_t>(d);
  } else {
    o.domain_id = dds.domain_id();
  }
  if (flags.isSet("dds-profile")) {
    o.profile_file = flags.get("dds-profile");
  } else if (env(o.vendor == bus::Vendor::FastDds ? "PANOPTES_FASTDDS_PROFILE" : "PANOPTES_CYCLONEDDS_PROFILE").empty() && site) {
    const std::string& p = o.vendor == bus::Vendor::FastDds ? dds.fastdds_profile() : dds.cyclonedds_profile();
    if (!p.empty()) o.profile_file = site->resolve(p).string();
  }
  o.partition = flags.isSet("partition") ? flags.get("partition") : (!env("PANOPTES_PARTITION").empty() ? env("PANOPTES_PARTITION") : dds.partition());
  if (site && !dds.security_dir().empty()) {
    const auto site_vendor = bus::parseVendor(dds.vendor());
    if (!site_vendor || o.vendor != *site_vendor)
      throw std::invalid_argument("the site is secured (dds.security_dir) and so single-vendor, dds.vendor '" + dds.vendor() +
                                  "'; this process was asked for " + std::string(bus::vendorName(o.vendor)) +
                                  " (secured Fast DDS and Cyclone DDS do not work together both ways: docs/dds.md)");
    const std::filesystem::path dir = site->resolve(dds.security_dir());
    o.security = bus::ParticipantOptions::Security::provisioned(dir.string(), (dir / identity).string());
    for (const std::string* f : {&o.security.identity_ca, &o.security.permissions_ca, &o.security.governance,
                                 &o.security.certificate, &o.security.private_key, &o.security.permissions})
      if (!std::filesystem::is_regular_file(*f))
        throw std::invalid_argument("DDS-Security: no " + *f + " for '" + identity +
                                    "' (provision the site: deploy/security/provision.sh --site SITE --out " + dir.string() +
                                    ")");
  }
  return o;
}

namespace node_setup {

void addCommonFlags(Flags& flags) {
  flags.option("config", "FILE", "site deployment file (protobuf text format)")
      .option("camera", "ID", "camera id from the site config")
      .option("node-id", "ID", "node id on the status topic (default: ROLE or ROLE-CAMERA)")
      .option("log-level", "LEVEL", "trace, debug, info, warn, error", "info")
      .option("status-period", "SECONDS", "NodeStatus period (default: the site's status_period_s, 1 s)");
  addDdsFlags(flags);
}

std::optional<spdlog::level::level_enum> logLevel(const Flags& flags, std::ostream& err) {
  try {
    return logging::parseLevel(flags.get("log-level"));
  } catch (const std::exception& e) {
    err << flags.program() << ": --log-level: " << e.what() << "\n";
    return std::nullopt;
  }
}

std::optional<double> statusPeriod(const Flags& flags, const config::LoadedSite* site, std::ostream& err) {
  if (!flags.isSet("status-period")) return site ? site->site.status_period_s() : 1.0;
  auto p = flags.getDouble("status-period", err);
  if (!p || *p <= 0) {
    err << flags.program() << ": --status-period must be a positive number of seconds\n";
    return std::nullopt;
  }
  return *p;
}

}  // namespace node_setup
}  // namespace panoptes
