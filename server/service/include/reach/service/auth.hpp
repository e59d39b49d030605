#pragma once
// Bearer tokens and roles. A token reads "rt.<id>.<secret>" (secret: 32 random bytes,
// base64url); the store keeps only a random salt and SHA-256(salt || secret), compared in
// constant time. Roles: admin (everything, tokens), operator (subjects, calibrations,
// sessions), supervisor (read everything, write nothing).
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <filesystem>
#include <string>

#include "reach/db/store.hpp"

namespace reach::service {

struct Principal {
  std::int64_t token_id = 0;
  std::string role;   // "admin" | "operator" | "supervisor"
  std::string label;
  bool can_write() const { return role == "admin" || role == "operator"; }
  bool is_admin() const { return role == "admin"; }
};

bool valid_role(const std::string& role);

class TokenAuth {
public:
  explicit TokenAuth(db::Store& store);
  struct Created {
    db::Token record;
    std::string token;  // shown once
  };
  Created create(const std::string& role, const std::string& label);
  // An admin token when the store has no active one (the first start), made once among
  // servers starting together on one database; nullopt when there is one.
  std::optional<Created> create_admin_if_none(const std::string& label);
  // Tokens are checked against a copy of the store's active ones. A token with an id above
  // every one in the copy (issued since, perhaps by another server) reloads it at once;
  // refresh() reloads it too, so another server's revocation counts here from the next refresh.
  std::optional<Principal> verify(const std::string& token);
  bool revoke(std::int64_t id);
  bool has_admin();
  void refresh();

private:
  void reload();  // with mutex_ held
  Created issued(const db::Token& rec, const std::string& secret);
  db::Store& store_;
  std::mutex mutex_;
  std::map<std::int64_t, db::Token> active_;
};

// Failed authentications per client address in a sliding minute; beyond the limit a client is
// refused (429) until its oldest failure is a minute old.
class FailureLimiter {
public:
  explicit FailureLimiter(int per_minute) : per_minute_(per_minute) {}
  bool blocked(const std::string& address);
  void failed(const std::string& address);

private:
  using Clock = std::chrono::steady_clock;
  void prune(std::deque<Clock::time_point>& q, Clock::time_point now) const;
  int per_minute_;
  std::mutex mutex_;
  std::map<std::string, std::deque<Clock::time_point>> failures_;
};

std::string sha256_hex(const std::string& data);
// Of a file, read in 64 KiB blocks (any size, bounded memory).
std::string file_sha256_hex(const std::filesystem::path& path);
std::string random_bytes(std::size_t n);           // from the OS CSPRNG (OpenSSL RAND_bytes)
std::string hex(const std::string& bytes);
std::string base64url(const std::string& bytes);   // no padding
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace reach::service
