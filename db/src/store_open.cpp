// Opening a store: the connection, the migrations under their lock; and what concerns the
// whole store (integrity, read-only, latencies).
#include <cstdio>
#include <ctime>

#include "migrations.hpp"
#include "store_impl.hpp"

namespace reach::db {

std::string utc_now() { return detail::utc_text(std::chrono::system_clock::now()); }

namespace detail {

std::string utc_text(std::chrono::system_clock::time_point when) {
  const auto secs = std::chrono::time_point_cast<std::chrono::seconds>(when);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(when - secs).count();
  const std::time_t t = std::chrono::system_clock::to_time_t(secs);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms));
  return buf;
}

void require_one_of(std::string_view param, const std::string& v, std::initializer_list<const char*> allowed) {
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return;
    if (!list.empty()) list += '|';
    list += a;
  }
  throw InvalidArgument(param, v, list);
}

void check_page(const PageRequest& p) {
  require_within("limit", p.limit, 1, 500);
  require(p.after_id >= 0, "after_id", std::to_string(p.after_id), ">= 0");
}

}  // namespace detail

int Store::Impl::read_schema_version() {
  auto u = q("SELECT COALESCE(MAX(version), 0) FROM schema_version", "schema_version");
  u->step();
  return u->i32(0);
}

void Store::Impl::migrate(const std::string& target, const StoreOptions& o) {
  const auto migrations = detail::migrations_for(conn->dialect(), o);
  const int newest = detail::newest_version(migrations);
  const std::string where = redacted_target(target);
  SharedLock lock(*conn);
  try {
    conn->exec("CREATE TABLE IF NOT EXISTS schema_version ("
               " version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied_utc TEXT NOT NULL)",
               "create_schema_version");
  } catch (const DbError& e) {
    throw DbError("open_failed", "open " + where + ": " + e.what());
  }
  report.schema_version_before = read_schema_version();
  if (report.schema_version_before > newest)
    throw DbError("migration_failed", "database " + where + " is at schema version " +
                                          std::to_string(report.schema_version_before) +
                                          ", newer than this program's newest migration " + std::to_string(newest));
  report.schema_version = report.schema_version_before;
  for (const auto& m : migrations) {
    if (m.version <= report.schema_version) continue;
    const std::string op = "migration " + m.name;
    try {
      Tx tx(*this, op);
      // Read again under the lock: another process may have applied it meanwhile.
      const int now_at = read_schema_version();
      if (now_at >= m.version) {
        report.schema_version = now_at;
        continue;
      }
      conn->exec(m.sql, op);
      q("INSERT INTO schema_version (version, name, applied_utc) VALUES (?1, ?2, ?3)", op)
          ->bind(1, m.version).bind(2, m.name).bind(3, utc_now()).run();
      tx.commit();
    } catch (const DbError& e) {
      throw DbError("migration_failed", "migration " + m.name + " (from version " +
                                            std::to_string(report.schema_version) + "): " + e.what());
    }
    report.schema_version = m.version;
  }
  latencies_s.clear();  // the migrations are not the service's write latency
}

Store::Store() = default;
Store::~Store() = default;

std::unique_ptr<Store> Store::open(const std::filesystem::path& target) { return open(target, StoreOptions{}); }

std::unique_ptr<Store> Store::open(const std::filesystem::path& target, const StoreOptions& options) {
  std::unique_ptr<Store> s(new Store());
  s->impl_ = std::make_unique<Impl>(detail::open_connection(target.string(), options, false));
  s->impl_->server_id = options.server_id;
  s->impl_->migrate(target.string(), options);
  s->impl_->recover_at_open();
  return s;
}

std::unique_ptr<Store> Store::open_read_only(const std::filesystem::path& target, const StoreOptions& options) {
  const std::string where = redacted_target(target.string());
  std::unique_ptr<Store> s(new Store());
  s->impl_ = std::make_unique<Impl>(detail::open_connection(target.string(), options, true));
  Impl& im = *s->impl_;
  int version = 0;
  try {
    version = im.read_schema_version();
  } catch (const DbError& e) {
    throw DbError("schema_mismatch", where + " has no schema_version table: not a reach database (" + e.what() + ")");
  }
  const int newest = detail::newest_version(detail::migrations_for(im.conn->dialect(), options));
  if (version != newest)
    throw DbError("schema_mismatch", where + " is at schema version " + std::to_string(version) +
                                         "; this program reads version " + std::to_string(newest) +
                                         " (open it once with `reach serve` to migrate)");
  im.report.schema_version_before = im.report.schema_version = version;
  return s;
}

int Store::newest_migration() { return detail::newest_version(detail::embedded_migrations(detail::Dialect::sqlite)); }

const OpenReport& Store::open_report() const { return impl_->report; }
int Store::schema_version() const { return impl_->report.schema_version; }

std::string Store::integrity_check() {
  return impl_->read([&] { return impl_->conn->integrity_check(); });
}

void Store::set_read_only(bool on) {
  impl_->read([&] { impl_->conn->set_read_only(on); });
}

std::vector<double> Store::take_write_latencies_s() {
  return impl_->read([&] {
    std::vector<double> out(impl_->latencies_s.begin(), impl_->latencies_s.end());
    impl_->latencies_s.clear();
    return out;
  });
}

}  // namespace reach::db
