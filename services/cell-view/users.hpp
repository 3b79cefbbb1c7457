#pragma once
// Who may use the page: a users file with salted PBKDF2 password hashes, one line per login, and the
// sessions of those logged in (a random token in a cookie).
//
//   # login   role       hash (deflash-cell-view hash-password prints it)
//   anna      operator   pbkdf2-sha256:200000:<salt, 32 hex digits>:<hash, 64 hex digits>
//   ben       viewer     pbkdf2-sha256:200000:...:...
//
// A viewer sees everything; an operator may also release and abort jobs.
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace deflash::cell_view {

enum class Role { viewer, operator_ };
const char* role_name(Role role);

struct User {
  std::string login;
  Role role = Role::viewer;
  std::string hash;  // pbkdf2-sha256:<iterations>:<salt hex>:<hash hex>
};

// Reads a users file. Throws Error naming the file and line for anything malformed (an unknown role, a hash
// not in the form above, a login twice).
std::vector<User> read_users(const std::filesystem::path& file);

// "pbkdf2-sha256:<iterations>:<salt>:<hash>" of `password` with a fresh random 16-byte salt.
std::string hash_password(const std::string& password, int iterations = 200000);
// Whether `password` matches `hash` (constant-time comparison); false for a malformed hash.
bool password_matches(const std::string& password, const std::string& hash);

struct Session {
  std::string login;
  Role role = Role::viewer;
  std::chrono::steady_clock::time_point expires;
};

class Users {
 public:
  explicit Users(std::vector<User> users, std::chrono::seconds session_lifetime = std::chrono::hours(12));

  // A new session token (64 hex digits) when login and password match; nullopt otherwise.
  std::optional<std::string> log_in(const std::string& login, const std::string& password);
  void log_out(const std::string& token);
  // The live session of a token; nullopt for unknown or expired ones.
  std::optional<Session> session(const std::string& token);
  bool empty() const { return users_.empty(); }

 private:
  std::vector<User> users_;
  std::chrono::seconds lifetime_;
  std::string decoy_;  // checked for an unknown login, so that it costs what a wrong password costs
  std::mutex mutex_;
  std::map<std::string, Session> sessions_;
};

}  // namespace deflash::cell_view
