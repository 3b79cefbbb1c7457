#pragma once
// DDS Security (OMG DDS-Security 1.1 with Cyclone's builtin plugins) for one participant: the files of an
// identity as `deploy/security init` lays out a site, a check of those files that names the file and the
// problem (Cyclone's own refusal of an expired or tampered file is a bare "security check failed"), and
// the participant QoS that turns security on. docs/security.md describes the site and its documents.
//
//   const auto files = dds::site_identity("/etc/deflash/dds-security", "registration");
//   dds::check_security_files(files);                 // throws Error: "... expired on 2026-03-01 ..."
//   dds::Participant participant(domain, &dds::security_qos(files));
#include <chrono>
#include <filesystem>
#include <string>

#include "deflash/dds/qos.hpp"

namespace deflash::dds {

struct SecurityFiles {
  std::filesystem::path identity_ca;     // identity CA certificate (PEM): signed every identity
  std::filesystem::path certificate;     // this identity's certificate (PEM)
  std::filesystem::path private_key;     // its private key (PEM, unencrypted)
  std::filesystem::path permissions_ca;  // permissions CA certificate (PEM): signed the documents
  std::filesystem::path governance;      // governance document, S/MIME signed
  std::filesystem::path permissions;     // this identity's permissions document, S/MIME signed
  std::filesystem::path crl;             // revoked identity certificates (PEM); empty: none
};

// <site>/identity_ca.pem, <site>/identities/<identity>/cert.pem, ... (crl.pem when it exists).
// Throws Error when the site has no such identity, listing the ones it has.
SecurityFiles site_identity(const std::filesystem::path& site, const std::string& identity);

// Checks with OpenSSL what Cyclone would refuse: every file readable and well-formed, the certificates
// within their validity at `now`, the identity certificate signed by the identity CA and not in the CRL,
// the governance and permissions documents signed by the permissions CA, and the permissions' grant valid
// at `now`. Throws Error naming the file and, for validity, when it expired (UTC).
void check_security_files(const SecurityFiles& files,
                          std::chrono::system_clock::time_point now = std::chrono::system_clock::now());

// Participant QoS with the dds.sec.* properties for these files and Cyclone's builtin plugins.
Qos security_qos(const SecurityFiles& files);

// The subject of a PEM certificate, e.g. "CN=deflashctl,O=deflash site", for messages.
std::string certificate_subject(const std::filesystem::path& certificate);

}  // namespace deflash::dds
