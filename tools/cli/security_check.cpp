#include "security_check.hpp"

#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <cstdio>
#include <filesystem>
#include <memory>

namespace panoptes::cli {
namespace {

namespace fs = std::filesystem;

struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
using Cert = std::unique_ptr<X509, X509Free>;

Cert readCert(const fs::path& p) {
  FILE* f = std::fopen(p.c_str(), "r");
  if (!f) return nullptr;
  Cert c(PEM_read_X509(f, nullptr, nullptr, nullptr));
  std::fclose(f);
  return c;
}

std::string commonName(X509* c) {
  char cn[256] = {};
  const int n = X509_NAME_get_text_by_NID(X509_get_subject_name(c), NID_commonName, cn, sizeof cn);
  return n > 0 ? std::string(cn, static_cast<std::size_t>(n)) : std::string();
}

// Days from now to the certificate's end (negative: expired).
int daysLeft(X509* c) {
  int days = 0, seconds = 0;
  ASN1_TIME_diff(&days, &seconds, nullptr, X509_get0_notAfter(c));
  return days;
}

}  // namespace

std::vector<std::string> siteIdentities(const config::Site& site) {
  std::vector<std::string> ids;
  for (const auto& c : site.cameras())
    if (c.enabled()) {
      ids.push_back("camera-" + c.id());
      ids.push_back("tracker-" + c.id());
    }
  for (const char* id : {"fusion", "alarm", "console", "operator"}) ids.push_back(id);
  return ids;
}

std::vector<std::string> checkSecurity(const config::LoadedSite& site, std::vector<std::string>* warnings) {
  std::vector<std::string> errors;
  const auto& dds = site.site.dds();
  if (dds.security_dir().empty()) return errors;
  const fs::path dir = site.resolve(dds.security_dir());
  auto need = [&](const fs::path& p) {
    if (fs::is_regular_file(p)) return true;
    errors.push_back(p.string() + ": missing (provision the site: deploy/security/provision.sh)");
    return false;
  };
  for (const char* f : {"permissions_ca.pem", "governance.p7s"}) need(dir / f);
  if (!need(dir / "identity_ca.pem")) return errors;
  Cert ca = readCert(dir / "identity_ca.pem");
  if (!ca) {
    errors.push_back((dir / "identity_ca.pem").string() + ": not a PEM certificate");
    return errors;
  }
  if (daysLeft(ca.get()) < 0) errors.push_back((dir / "identity_ca.pem").string() + ": the identity CA has expired");
  std::unique_ptr<X509_STORE, decltype(&X509_STORE_free)> store(X509_STORE_new(), X509_STORE_free);
  X509_STORE_add_cert(store.get(), ca.get());
  for (const auto& id : siteIdentities(site.site)) {
    const fs::path own = dir / id;
    const bool ok = need(own / "cert.pem") & need(own / "key.pem") & need(own / "permissions.p7s");
    if (!ok) continue;
    Cert c = readCert(own / "cert.pem");
    const std::string where = (own / "cert.pem").string();
    if (!c) {
      errors.push_back(where + ": not a PEM certificate");
      continue;
    }
    if (const std::string cn = commonName(c.get()); cn != id)
      errors.push_back(where + ": is for '" + cn + "', not '" + id + "' (its subject's CN must be the node id)");
    if (const int left = daysLeft(c.get()); left < 0) {
      errors.push_back(where + ": expired " + std::to_string(-left) + " day(s) ago");
    } else if (left < 30 && warnings) {
      warnings->push_back(where + ": expires in " + std::to_string(left) + " day(s)");
    }
    std::unique_ptr<X509_STORE_CTX, decltype(&X509_STORE_CTX_free)> ctx(X509_STORE_CTX_new(), X509_STORE_CTX_free);
    X509_STORE_CTX_init(ctx.get(), store.get(), c.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1) {
      const int e = X509_STORE_CTX_get_error(ctx.get());
      if (e != X509_V_ERR_CERT_HAS_EXPIRED)
        errors.push_back(where + ": not signed by the site's identity CA (" + X509_verify_cert_error_string(e) + ")");
    }
  }
  return errors;
}

}  // namespace panoptes::cli
