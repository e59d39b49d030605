#include "reach/service/auth.hpp"

#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>

#include "reach/core/errors.hpp"

namespace reach::service {

bool valid_role(const std::string& role) { return role == "admin" || role == "operator" || role == "supervisor"; }

std::string random_bytes(std::size_t n) {
  std::string out(n, '\0');
  if (RAND_bytes(reinterpret_cast<unsigned char*>(out.data()), static_cast<int>(n)) != 1)
    throw Error("auth.random_failed", "the operating system's random number generator failed");
  return out;
}

std::string hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (unsigned char c : bytes) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

std::string base64url(const std::string& bytes) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
    out += a[(v >> 6) & 63];
    out += a[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
    out += a[(v >> 6) & 63];
  }
  return out;
}

std::string sha256_hex(const std::string& data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_Digest(data.data(), data.size(), digest, &len, EVP_sha256(), nullptr) != 1)
    throw Error("auth.hash_failed", "SHA-256 failed");
  return hex(std::string(reinterpret_cast<const char*>(digest), len));
}

std::string file_sha256_hex(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("data.not_found", "cannot read " + path.string() + " to hash it");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw Error("auth.hash_failed", "SHA-256 failed");
  std::vector<char> block(1 << 16);
  while (in) {
    in.read(block.data(), static_cast<std::streamsize>(block.size()));
    if (in.gcount() > 0 && EVP_DigestUpdate(ctx.get(), block.data(), static_cast<std::size_t>(in.gcount())) != 1)
      throw Error("auth.hash_failed", "SHA-256 failed");
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), digest, &len) != 1) throw Error("auth.hash_failed", "SHA-256 failed");
  return hex(std::string(reinterpret_cast<const char*>(digest), len));
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

TokenAuth::TokenAuth(db::Store& store) : store_(store) { reload(); }

void TokenAuth::reload() {
  std::map<std::int64_t, db::Token> m;
  for (auto& t : store_.active_tokens()) m[t.id] = t;
  active_ = std::move(m);
}

void TokenAuth::refresh() {
  std::lock_guard lock(mutex_);
  reload();
}

TokenAuth::Created TokenAuth::issued(const db::Token& rec, const std::string& secret) {
  std::lock_guard lock(mutex_);
  reload();
  return {rec, "rt." + std::to_string(rec.id) + "." + secret};
}

TokenAuth::Created TokenAuth::create(const std::string& role, const std::string& label) {
  if (!valid_role(role)) throw InvalidArgument("role", "'" + role + "'", "admin | operator | supervisor");
  const std::string secret = base64url(random_bytes(32));
  const std::string salt = hex(random_bytes(16));
  return issued(store_.insert_token(role, label, salt, sha256_hex(salt + secret)), secret);
}

std::optional<TokenAuth::Created> TokenAuth::create_admin_if_none(const std::string& label) {
  const std::string secret = base64url(random_bytes(32));
  const std::string salt = hex(random_bytes(16));
  const auto rec = store_.insert_admin_token_if_none(label, salt, sha256_hex(salt + secret));
  if (!rec) return std::nullopt;
  return issued(*rec, secret);
}

std::optional<Principal> TokenAuth::verify(const std::string& token) {
  // rt.<id>.<secret>
  if (token.size() > 200 || token.rfind("rt.", 0) != 0) return std::nullopt;
  const auto dot = token.find('.', 3);
  if (dot == std::string::npos || dot == 3 || dot - 3 > 18) return std::nullopt;
  std::int64_t id = 0;
  for (std::size_t i = 3; i < dot; ++i) {
    if (token[i] < '0' || token[i] > '9') return std::nullopt;
    id = id * 10 + (token[i] - '0');
  }
  const std::string secret = token.substr(dot + 1);
  db::Token t;
  {
    std::lock_guard lock(mutex_);
    auto it = active_.find(id);
    // An id above every one known is a token issued since, perhaps by another server (ids only
    // grow); a lower unknown one was revoked or never was.
    if (it == active_.end() && (active_.empty() || id > active_.rbegin()->first)) {
      try {
        reload();
      } catch (const db::DbError&) {
        // The store is away: the copy answers.
      }
      it = active_.find(id);
    }
    if (it == active_.end()) {
      // Hash anyway so an unknown id costs the same time as a wrong secret.
      (void)sha256_hex(secret);
      return std::nullopt;
    }
    t = it->second;
  }
  if (!constant_time_equal(sha256_hex(t.salt_hex + secret), t.hash_hex)) return std::nullopt;
  return Principal{t.id, t.role, t.label};
}

bool TokenAuth::revoke(std::int64_t id) {
  const bool ok = store_.revoke_token(id);
  std::lock_guard lock(mutex_);
  reload();
  return ok;
}

bool TokenAuth::has_admin() {
  std::lock_guard lock(mutex_);
  for (const auto& [id, t] : active_)
    if (t.role == "admin") return true;
  return false;
}

void FailureLimiter::prune(std::deque<Clock::time_point>& q, Clock::time_point now) const {
  while (!q.empty() && now - q.front() > std::chrono::minutes(1)) q.pop_front();
}

bool FailureLimiter::blocked(const std::string& address) {
  std::lock_guard lock(mutex_);
  auto it = failures_.find(address);
  if (it == failures_.end()) return false;
  prune(it->second, Clock::now());
  if (it->second.empty()) {
    failures_.erase(it);
    return false;
  }
  return static_cast<int>(it->second.size()) >= per_minute_;
}

void FailureLimiter::failed(const std::string& address) {
  std::lock_guard lock(mutex_);
  auto& q = failures_[address];
  prune(q, Clock::now());
  q.push_back(Clock::now());
  // Bound the memory a flood of addresses can take.
  if (failures_.size() > 10000) failures_.erase(failures_.begin());
}

}  // namespace reach::service
