#pragma once
// A throw-away PKI for the TLS tests, made with the openssl command line:
// a CA, a server certificate for 127.0.0.1 and localhost, a client
// certificate, and a second CA that signed neither (a server the sink must
// not trust). ECDSA P-256, valid for a day.
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "support/process.hpp"

namespace panoptes::testing {

struct TestPki {
  std::filesystem::path ca, other_ca, server_cert, server_key, client_cert, client_key;
  bool ok = false;
  std::string log;  // openssl's output, when something failed
};

inline TestPki makeTestPki(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  TestPki p;
  p.ca = dir / "ca.pem";
  p.other_ca = dir / "other-ca.pem";
  p.server_cert = dir / "server.pem";
  p.server_key = dir / "server.key";
  p.client_cert = dir / "client.pem";
  p.client_key = dir / "client.key";
  p.log = (dir / "openssl.log").string();
  auto run = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "/usr/bin/openssl");
    Process proc(args, {}, p.log + "." + std::to_string(std::hash<std::string>{}(args[1] + args.back())));
    return proc.wait(std::chrono::seconds(30)) == 0;
  };
  const std::string ec = "ec", curve = "ec_paramgen_curve:P-256";
  auto ca = [&](const fs::path& cert, const fs::path& key, const std::string& cn) {
    return run({"req", "-x509", "-newkey", ec, "-pkeyopt", curve, "-nodes", "-keyout", key.string(), "-out",
                cert.string(), "-days", "1", "-subj", "/CN=" + cn, "-addext", "basicConstraints=critical,CA:TRUE",
                "-addext", "keyUsage=critical,keyCertSign,cRLSign"});
  };
  auto leaf = [&](const fs::path& cert, const fs::path& key, const std::string& cn, const std::string& ext) {
    const fs::path csr = cert.string() + ".csr", extfile = cert.string() + ".ext";
    std::ofstream(extfile) << ext << "\n";
    return run({"req", "-new", "-newkey", ec, "-pkeyopt", curve, "-nodes", "-keyout", key.string(), "-out", csr.string(),
                "-subj", "/CN=" + cn}) &&
           run({"x509", "-req", "-in", csr.string(), "-CA", p.ca.string(), "-CAkey", (dir / "ca.key").string(),
                "-CAcreateserial", "-days", "1", "-extfile", extfile.string(), "-out", cert.string()});
  };
  p.ok = ca(p.ca, dir / "ca.key", "Panoptes test CA") && ca(p.other_ca, dir / "other-ca.key", "Someone else's CA") &&
         leaf(p.server_cert, p.server_key, "127.0.0.1",
              "subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth") &&
         leaf(p.client_cert, p.client_key, "alarm-node", "extendedKeyUsage=clientAuth");
  return p;
}

}  // namespace panoptes::testing
