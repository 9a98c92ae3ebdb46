#pragma once
// `panoptes config check` on a secured site (dds.security_dir): the
// DDS-Security files of every process the site runs, read with OpenSSL.
#include <string>
#include <vector>

#include "panoptes/common/config.hpp"

namespace panoptes::cli {

// The identities a site's processes join with: camera-<id> and
// tracker-<id> of each enabled camera, fusion, alarm, console, operator.
std::vector<std::string> siteIdentities(const config::Site& site);

// Problems with the site's DDS-Security files, one line each naming the
// file ("<dir>/fusion/cert.pem: expired on 2026-12-01 ..."); `warnings`
// gets certificates that expire within 30 days. Empty: all good, or the
// site is not secured.
std::vector<std::string> checkSecurity(const config::LoadedSite& site, std::vector<std::string>* warnings);

}  // namespace panoptes::cli
