#include "deflash/dds/security.hpp"

#include <dds/dds.h>
#include <dds/security/dds_security_api_defs.h>
#include <openssl/bio.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <algorithm>
#include <ctime>
#include <iomanip>
#include <memory>
#include <sstream>
#include <vector>

#include "deflash/core/error.hpp"

namespace deflash::dds {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::system_clock;

struct BioFree {
  void operator()(BIO* bio) const { BIO_free(bio); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct CrlFree {
  void operator()(X509_CRL* x) const { X509_CRL_free(x); }
};
struct Pkcs7Free {
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
struct StoreFree {
  void operator()(X509_STORE* s) const { X509_STORE_free(s); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Certificate = std::unique_ptr<X509, X509Free>;

std::string utc_text(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return text;
}

std::time_t to_time(const ASN1_TIME* time, const fs::path& file) {
  std::tm tm{};
  require(time && ASN1_TIME_to_tm(time, &tm) == 1, file.string() + ": the certificate's validity dates cannot be read");
  return timegm(&tm);
}

Bio open_file(const fs::path& file, const char* what) {
  require(!file.empty(), std::string("DDS Security: no ") + what + " file given");
  Bio bio(BIO_new_file(file.c_str(), "r"));
  require(bio != nullptr, std::string("DDS Security: cannot read the ") + what + " " + file.string() +
                              (fs::exists(file) ? " (permissions?)" : " (no such file)"));
  return bio;
}

Certificate read_certificate(const fs::path& file, const char* what) {
  Bio bio = open_file(file, what);
  Certificate certificate(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  require(certificate != nullptr,
          std::string("DDS Security: the ") + what + " " + file.string() + " is not a PEM certificate (damaged?)");
  return certificate;
}

std::string subject_text(X509* certificate) {
  Bio bio(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(bio.get(), X509_get_subject_name(certificate), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long size = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

// Refuses a certificate outside its validity, saying when it expired (or starts).
void check_validity(X509* certificate, const fs::path& file, const char* what, std::time_t now) {
  const std::time_t not_before = to_time(X509_get0_notBefore(certificate), file);
  const std::time_t not_after = to_time(X509_get0_notAfter(certificate), file);
  const std::string who = std::string("DDS Security: the ") + what + " " + file.string() + " (" +
                          subject_text(certificate) + ")";
  require(now <= not_after, who + " expired on " + utc_text(not_after) +
                                "; renew it (deploy/security renew, docs/security.md) and restart the process");
  require(now >= not_before, who + " is not valid before " + utc_text(not_before) +
                                 " (check this host's clock, it says " + utc_text(now) + ")");
}

// A comma-separated RFC 2253 name as a sorted list of its parts, so that equal names compare equal
// whatever order a tool wrote their parts in.
std::vector<std::string> name_parts(const std::string& name) {
  std::vector<std::string> parts;
  std::stringstream in(name);
  std::string part;
  while (std::getline(in, part, ',')) {
    part.erase(0, part.find_first_not_of(' '));
    if (!part.empty()) parts.push_back(part);
  }
  std::sort(parts.begin(), parts.end());
  return parts;
}

std::string element_text(const std::string& xml, const std::string& element) {
  const std::string open = "<" + element + ">", close = "</" + element + ">";
  const auto begin = xml.find(open);
  if (begin == std::string::npos) return {};
  const auto end = xml.find(close, begin);
  if (end == std::string::npos) return {};
  return xml.substr(begin + open.size(), end - begin - open.size());
}

// "2026-12-19T22:51:10Z" (the form deploy/security writes; a numeric offset is not accepted).
bool parse_iso_utc(std::string text, std::time_t& out) {
  text.erase(0, text.find_first_not_of(" \n\t"));
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return false;
  out = timegm(&tm);
  return true;
}

// Verifies an S/MIME document against the permissions CA (as Cyclone's access control does) and returns
// its content.
std::string verified_document(const fs::path& file, const char* what, X509* permissions_ca,
                              const fs::path& permissions_ca_file) {
  Bio bio = open_file(file, what);
  BIO* content_raw = nullptr;
  std::unique_ptr<PKCS7, Pkcs7Free> pkcs7(SMIME_read_PKCS7(bio.get(), &content_raw));
  Bio content(content_raw);
  require(pkcs7 != nullptr && content != nullptr,
          std::string("DDS Security: the ") + what + " " + file.string() + " is not an S/MIME signed document");
  std::unique_ptr<X509_STORE, StoreFree> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), permissions_ca);
  Bio out(BIO_new(BIO_s_mem()));
  require(PKCS7_verify(pkcs7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) == 1,
          std::string("DDS Security: the ") + what + " " + file.string() +
              " does not verify against the permissions CA " + permissions_ca_file.string() +
              ": it was changed after it was signed, or signed by another CA (sign it again: deploy/security)");
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

void check_permissions_document(const std::string& xml, const fs::path& file, X509* certificate,
                                const fs::path& certificate_file, std::time_t now) {
  const std::string subject = element_text(xml, "subject_name");
  require(name_parts(subject) == name_parts(subject_text(certificate)),
          "DDS Security: the permissions " + file.string() + " are for '" + subject + "', not for the identity " +
              certificate_file.string() + " (" + subject_text(certificate) + ")");
  std::time_t not_before = 0, not_after = 0;
  require(parse_iso_utc(element_text(xml, "not_before"), not_before) &&
              parse_iso_utc(element_text(xml, "not_after"), not_after),
          "DDS Security: the permissions " + file.string() + " have no readable <validity> (not_before, not_after)");
  require(now <= not_after, "DDS Security: the permissions " + file.string() + " expired on " + utc_text(not_after) +
                                "; renew them (deploy/security renew, docs/security.md) and restart the process");
  require(now >= not_before, "DDS Security: the permissions " + file.string() + " are not valid before " +
                                 utc_text(not_before) + " (check this host's clock)");
}

void check_not_revoked(const fs::path& crl_file, X509* certificate, const fs::path& certificate_file, X509* ca,
                       const fs::path& ca_file) {
  Bio bio = open_file(crl_file, "certificate revocation list");
  std::unique_ptr<X509_CRL, CrlFree> crl(PEM_read_bio_X509_CRL(bio.get(), nullptr, nullptr, nullptr));
  require(crl != nullptr, "DDS Security: the certificate revocation list " + crl_file.string() + " is not a PEM CRL");
  require(X509_CRL_verify(crl.get(), X509_get0_pubkey(ca)) == 1,
          "DDS Security: the certificate revocation list " + crl_file.string() + " is not signed by the identity CA " +
              ca_file.string());
  X509_REVOKED* revoked = nullptr;
  if (X509_CRL_get0_by_cert(crl.get(), &revoked, certificate) == 1) {
    std::string when;
    if (const ASN1_TIME* date = X509_REVOKED_get0_revocationDate(revoked)) {
      when = " on " + utc_text(to_time(date, crl_file));
    }
    throw Error("DDS Security: the identity certificate " + certificate_file.string() + " (" +
                subject_text(certificate) + ") was revoked" + when + " (listed in " + crl_file.string() +
                "); this identity may no longer join: issue a new one (docs/security.md)");
  }
}

void set_property(Qos& qos, const char* name, const std::string& value) { dds_qset_prop(qos.get(), name, value.c_str()); }

std::string file_uri(const fs::path& path) { return "file:" + fs::absolute(path).string(); }

}  // namespace

SecurityFiles site_identity(const fs::path& site, const std::string& identity) {
  const fs::path dir = site / "identities" / identity;
  if (!fs::is_directory(dir)) {
    std::string have;
    std::error_code ignored;
    for (const auto& entry : fs::directory_iterator(site / "identities", ignored)) {
      have += (have.empty() ? "" : ", ") + entry.path().filename().string();
    }
    throw Error("DDS Security: the site " + site.string() + " has no identity '" + identity + "' (" +
                (have.empty() ? std::string("no identities/ at all: make one with deploy/security init")
                              : "it has: " + have) +
                ")");
  }
  SecurityFiles files;
  files.identity_ca = site / "identity_ca.pem";
  files.certificate = dir / "cert.pem";
  files.private_key = dir / "key.pem";
  files.permissions_ca = site / "permissions_ca.pem";
  files.governance = site / "governance.p7s";
  files.permissions = dir / "permissions.p7s";
  if (fs::exists(site / "crl.pem")) files.crl = site / "crl.pem";
  return files;
}

void check_security_files(const SecurityFiles& files, Clock::time_point now_point) {
  const std::time_t now = Clock::to_time_t(now_point);
  const Certificate identity_ca = read_certificate(files.identity_ca, "identity CA");
  check_validity(identity_ca.get(), files.identity_ca, "identity CA", now);
  const Certificate certificate = read_certificate(files.certificate, "identity certificate");
  check_validity(certificate.get(), files.certificate, "identity certificate", now);
  require(X509_verify(certificate.get(), X509_get0_pubkey(identity_ca.get())) == 1,
          "DDS Security: the identity certificate " + files.certificate.string() + " (" +
              subject_text(certificate.get()) + ") is not signed by the identity CA " + files.identity_ca.string() +
              " (another site's, or changed)");
  {
    Bio key_bio = open_file(files.private_key, "private key");
    EVP_PKEY* key = PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr);
    require(key != nullptr,
            "DDS Security: the private key " + files.private_key.string() + " is not an unencrypted PEM key");
    const int matches = X509_check_private_key(certificate.get(), key);
    EVP_PKEY_free(key);
    require(matches == 1, "DDS Security: the private key " + files.private_key.string() +
                              " does not belong to the certificate " + files.certificate.string());
  }
  if (!files.crl.empty()) {
    check_not_revoked(files.crl, certificate.get(), files.certificate, identity_ca.get(), files.identity_ca);
  }
  const Certificate permissions_ca = read_certificate(files.permissions_ca, "permissions CA");
  check_validity(permissions_ca.get(), files.permissions_ca, "permissions CA", now);
  (void)verified_document(files.governance, "governance", permissions_ca.get(), files.permissions_ca);
  const std::string permissions =
      verified_document(files.permissions, "permissions", permissions_ca.get(), files.permissions_ca);
  check_permissions_document(permissions, files.permissions, certificate.get(), files.certificate, now);
}

Qos security_qos(const SecurityFiles& files) {
  Qos qos;
  // Cyclone finds its builtin plugins by these short names (Debian: in libddsc0debian/, on its search path).
  set_property(qos, DDS_SEC_PROP_AUTH_LIBRARY_PATH, "dds_security_auth");
  set_property(qos, DDS_SEC_PROP_AUTH_LIBRARY_INIT, "init_authentication");
  set_property(qos, DDS_SEC_PROP_AUTH_LIBRARY_FINALIZE, "finalize_authentication");
  set_property(qos, DDS_SEC_PROP_ACCESS_LIBRARY_PATH, "dds_security_ac");
  set_property(qos, DDS_SEC_PROP_ACCESS_LIBRARY_INIT, "init_access_control");
  set_property(qos, DDS_SEC_PROP_ACCESS_LIBRARY_FINALIZE, "finalize_access_control");
  set_property(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_PATH, "dds_security_crypto");
  set_property(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_INIT, "init_crypto");
  set_property(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_FINALIZE, "finalize_crypto");
  set_property(qos, DDS_SEC_PROP_AUTH_IDENTITY_CA, file_uri(files.identity_ca));
  set_property(qos, DDS_SEC_PROP_AUTH_IDENTITY_CERT, file_uri(files.certificate));
  set_property(qos, DDS_SEC_PROP_AUTH_PRIV_KEY, file_uri(files.private_key));
  set_property(qos, DDS_SEC_PROP_ACCESS_PERMISSIONS_CA, file_uri(files.permissions_ca));
  set_property(qos, DDS_SEC_PROP_ACCESS_GOVERNANCE, file_uri(files.governance));
  set_property(qos, DDS_SEC_PROP_ACCESS_PERMISSIONS, file_uri(files.permissions));
  if (!files.crl.empty()) set_property(qos, ORG_ECLIPSE_CYCLONEDDS_SEC_AUTH_CRL, file_uri(files.crl));
  return qos;
}

std::string certificate_subject(const fs::path& certificate) {
  return subject_text(read_certificate(certificate, "identity certificate").get());
}

}  // namespace deflash::dds
