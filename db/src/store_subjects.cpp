// Subjects and API tokens.
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Subject> subject_columns = {
    {"id", &Subject::id}, {"code", &Subject::code}, {"notes", &Subject::notes},
    {"created_utc", &Subject::created_utc}, {"updated_utc", &Subject::updated_utc}};

const Columns<Token> token_columns = {
    {"id", &Token::id}, {"role", &Token::role}, {"label", &Token::label}, {"salt_hex", &Token::salt_hex},
    {"hash_hex", &Token::hash_hex}, {"created_utc", &Token::created_utc},
    {"revoked_utc", &Token::revoked_utc}};

void require_code(const std::string& code) { require(!code.empty(), "code", "\"\"", "a non-empty code"); }

}  // namespace

// --- subjects ---------------------------------------------------------------------------------
Subject Store::insert_subject(const std::string& code, const std::string& notes) {
  require_code(code);
  return impl_->write("insert_subject", [&] {
    const std::string now = utc_now();
    return impl_->insert("subjects", subject_columns,
                         Subject{.code = code, .notes = notes, .created_utc = now, .updated_utc = now}, "insert_subject");
  });
}

std::optional<Subject> Store::subject(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(subject_columns, "subjects", id); });
}

Page<Subject> Store::subjects(const PageRequest& page) { return impl_->list(subject_columns, "subjects", page); }

std::optional<Subject> Store::update_subject(std::int64_t id, const std::optional<std::string>& code,
                                             const std::optional<std::string>& notes) {
  if (code) require_code(*code);
  return impl_->write("update_subject", [&]() -> std::optional<Subject> {
    impl_->q("UPDATE subjects SET code = COALESCE(?2, code), notes = COALESCE(?3, notes), updated_utc = ?4"
             " WHERE id = ?1",
             "update_subject")
        ->bind(1, id).bind(2, code).bind(3, notes).bind(4, utc_now()).run();
    if (impl_->changes() == 0) return std::nullopt;
    return impl_->by_id(subject_columns, "subjects", id);
  });
}

bool Store::delete_subject(std::int64_t id) {
  return impl_->write("delete_subject", [&] {
    impl_->q("DELETE FROM subjects WHERE id = ?1", "delete_subject")->bind(1, id).run();  // cascades
    return impl_->changes() > 0;
  });
}

// --- tokens -----------------------------------------------------------------------------------
Token Store::insert_token(const std::string& role, const std::string& label, const std::string& salt_hex,
                          const std::string& hash_hex) {
  detail::require_one_of("role", role, {"admin", "operator", "supervisor"});
  return impl_->write("insert_token", [&] {
    return impl_->insert(
        "tokens", token_columns,
        Token{.role = role, .label = label, .salt_hex = salt_hex, .hash_hex = hash_hex, .created_utc = utc_now(), .revoked_utc = {}},
        "insert_token");
  });
}

std::optional<Token> Store::insert_admin_token_if_none(const std::string& label, const std::string& salt_hex,
                                                       const std::string& hash_hex) {
  return impl_->write_once_among_servers("insert_admin_token_if_none", [&]() -> std::optional<Token> {
    auto u = impl_->q("SELECT COUNT(*) FROM tokens WHERE role = 'admin' AND revoked_utc IS NULL", "insert_admin_token_if_none");
    u->step();
    if (u->i64(0) != 0) return std::nullopt;
    return impl_->insert(
        "tokens", token_columns,
        Token{.role = "admin", .label = label, .salt_hex = salt_hex, .hash_hex = hash_hex, .created_utc = utc_now(), .revoked_utc = {}},
        "insert_admin_token_if_none");
  });
}

std::vector<Token> Store::active_tokens() {
  return impl_->read([&] {
    return impl_->all(impl_->q(detail::select_sql(token_columns, "tokens", "WHERE revoked_utc IS NULL ORDER BY id"),
                               "active_tokens"),
                      token_columns);
  });
}

Page<Token> Store::tokens(const PageRequest& page) { return impl_->list(token_columns, "tokens", page); }

bool Store::revoke_token(std::int64_t id) {
  return impl_->write("revoke_token", [&] {
    impl_->q("UPDATE tokens SET revoked_utc = ?2 WHERE id = ?1 AND revoked_utc IS NULL", "revoke_token")
        ->bind(1, id).bind(2, utc_now()).run();
    return impl_->changes() > 0;
  });
}

}  // namespace reach::db
