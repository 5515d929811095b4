// Tests of the building blocks: SQLite wrappers, schema versioning, SHA-256, files, ids, times.
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "snowsph/store/error.hpp"
#include "snowsph/store/job_store.hpp"
#include "snowsph/store/schema.hpp"
#include "snowsph/store/sha256.hpp"
#include "snowsph/store/sqlite.hpp"
#include "snowsph/store/util.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;
using namespace snowsph::store;
using snowsph::store::testing::TempDir;

namespace {

std::int64_t scalar(Connection& c, const std::string& sql) {
    Statement st(c, sql);
    EXPECT_TRUE(st.step());
    return st.column_int64(0);
}

// Tiny shape matcher (std::regex trips GCC 12 warnings under sanitizers): in the pattern,
// '9' stands for a decimal digit, 'x' for a lower-case hex digit; anything else is literal.
bool has_shape(const std::string& s, const std::string& pattern) {
    if (s.size() != pattern.size()) return false;
    for (std::size_t i = 0; i < s.size(); ++i) {
        const char c = s[i], p = pattern[i];
        const bool digit = c >= '0' && c <= '9';
        if (p == '9' ? !digit : p == 'x' ? !(digit || (c >= 'a' && c <= 'f')) : c != p) return false;
    }
    return true;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace

TEST(Sqlite, ConnectionUsesWalAndForeignKeys) {
    TempDir dir;
    Connection c(dir.file("a.db"));
    EXPECT_EQ(c.journal_mode(), "wal");
    EXPECT_EQ(scalar(c, "PRAGMA foreign_keys"), 1);
    EXPECT_EQ(scalar(c, "PRAGMA busy_timeout"), 5000);
    Connection c2(dir.file("b.db"), ConnectionOptions{1234});
    EXPECT_EQ(scalar(c2, "PRAGMA busy_timeout"), 1234);
}

TEST(Sqlite, StatementBindsAndReads) {
    Connection c(":memory:");
    c.exec("CREATE TABLE t (i INTEGER, d REAL, s TEXT, n REAL)");
    Statement ins(c, "INSERT INTO t VALUES (?, ?, ?, ?)");
    ins.bind(1, std::int64_t{1} << 40);
    ins.bind(2, 2.5);
    ins.bind(3, std::string("h\xc3\xa9llo"));
    ins.bind(4, std::optional<double>{});
    ins.run();
    ins.reset();
    ins.bind(1, 7);
    ins.bind_null(2);
    ins.bind_text_or_null(3, "");
    ins.bind(4, std::optional<double>{1.0});
    ins.run();
    Statement sel(c, "SELECT i, d, s, n FROM t ORDER BY i DESC");
    ASSERT_TRUE(sel.step());
    EXPECT_EQ(sel.column_count(), 4);
    EXPECT_EQ(sel.column_int64(0), std::int64_t{1} << 40);
    EXPECT_DOUBLE_EQ(sel.column_double(1), 2.5);
    EXPECT_EQ(sel.column_text(2), "h\xc3\xa9llo");
    EXPECT_FALSE(sel.column_optional_double(3).has_value());
    ASSERT_TRUE(sel.step());
    EXPECT_TRUE(sel.column_is_null(1));
    EXPECT_TRUE(sel.column_is_null(2));
    EXPECT_EQ(sel.column_text(2), "");
    EXPECT_EQ(sel.column_optional_double(3), 1.0);
    EXPECT_FALSE(sel.step());
}

TEST(Sqlite, ErrorsCarryMessageAndSql) {
    Connection c(":memory:");
    try {
        Statement st(c, "SELEKT 1");
        FAIL() << "no exception";
    } catch (const StoreError& e) {
        EXPECT_NE(std::string(e.what()).find("syntax error"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("SELEKT 1"), std::string::npos) << e.what();
        EXPECT_EQ(e.sql(), "SELEKT 1");
        EXPECT_FALSE(e.is_constraint());
    }
    c.exec("CREATE TABLE u (x TEXT UNIQUE)");
    c.exec("INSERT INTO u VALUES ('a')");
    try {
        c.exec("INSERT INTO u VALUES ('a')");
        FAIL() << "no exception";
    } catch (const StoreError& e) {
        EXPECT_TRUE(e.is_constraint()) << e.what();
    }
}

TEST(Sqlite, TransactionRollsBackUnlessCommitted) {
    TempDir dir;
    Connection c(dir.file("t.db"));
    c.exec("CREATE TABLE t (x INTEGER)");
    {
        Transaction tx(c);
        c.exec("INSERT INTO t VALUES (1)");
    }
    EXPECT_EQ(scalar(c, "SELECT COUNT(*) FROM t"), 0);
    {
        Transaction tx(c, TransactionMode::Immediate);
        c.exec("INSERT INTO t VALUES (2)");
        tx.commit();
    }
    EXPECT_EQ(scalar(c, "SELECT COUNT(*) FROM t"), 1);
    try {
        Transaction tx(c);
        c.exec("INSERT INTO t VALUES (3)");
        throw std::runtime_error("boom");
    } catch (const std::runtime_error&) {
    }
    EXPECT_EQ(scalar(c, "SELECT COUNT(*) FROM t"), 1);
    // A second writer cannot start an IMMEDIATE transaction while the first holds the lock.
    Connection other(dir.file("t.db"), ConnectionOptions{50});
    Transaction hold(c, TransactionMode::Immediate);
    EXPECT_THROW(Transaction(other, TransactionMode::Immediate), StoreError);
}

TEST(Schema, FreshDatabaseGetsCurrentVersion) {
    TempDir dir;
    { JobStore store(dir.file("s.db")); }
    Connection c(dir.file("s.db"));
    EXPECT_EQ(schema_version(c), kSchemaVersion);
    EXPECT_EQ(kSchemaVersion, 1);
    EXPECT_EQ(scalar(c, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name IN "
                        "('jobs', 'metrics', 'series', 'artifacts')"),
              4);
    EXPECT_EQ(scalar(c, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'series_job_name_t'"), 1);
    { JobStore again(dir.file("s.db")); }  // reopening an up-to-date file is a no-op
    EXPECT_EQ(schema_version(c), kSchemaVersion);
}

TEST(Schema, NewerVersionIsRefused) {
    TempDir dir;
    {
        Connection c(dir.file("n.db"));
        c.exec("PRAGMA user_version = 7");
    }
    try {
        JobStore store(dir.file("n.db"));
        FAIL() << "no exception";
    } catch (const StoreError& e) {
        EXPECT_NE(std::string(e.what()).find(
                      "database schema version 7 is newer than this snowsph (knows up to 1)"),
                  std::string::npos)
            << e.what();
    }
}

TEST(Schema, MigratesEmptyFileAndRollsBackFailedSteps) {
    TempDir dir;
    const fs::path empty = dir.path / "empty.db";
    std::ofstream(empty).close();  // zero bytes: a valid, empty SQLite database (version 0)
    {
        JobStore store(empty.string());
        EXPECT_TRUE(store.submit("{}", "{}").job.status == status::accepted);
    }
    Connection c(empty.string());
    EXPECT_EQ(schema_version(c), 1);

    // A version-0 file whose migration fails midway is left exactly as it was.
    Connection bad(dir.file("bad.db"));
    bad.exec("CREATE TABLE metrics (unrelated INTEGER)");  // step 1 first creates jobs, then clashes
    EXPECT_THROW(migrate(bad), StoreError);
    EXPECT_EQ(schema_version(bad), 0);
    EXPECT_EQ(scalar(bad, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'jobs'"), 0);
}

TEST(Schema, ConcurrentOpenersOfFreshFile) {
    // Switching a new file to WAL and migrating it must not fail for whoever comes second.
    TempDir dir;
    for (int round = 0; round < 10; ++round) {
        const std::string db = dir.file("fresh" + std::to_string(round) + ".db");
        std::atomic<int> ready{0}, errors{0};
        std::vector<std::thread> threads;
        for (int t = 0; t < 4; ++t) {
            threads.emplace_back([&] {
                ready.fetch_add(1);
                while (ready.load() < 4) std::this_thread::yield();
                try {
                    JobStore store(db);
                    store.submit("{}", "{}");
                } catch (const std::exception& e) {
                    ADD_FAILURE() << e.what();
                    errors.fetch_add(1);
                }
            });
        }
        for (auto& th : threads) th.join();
        ASSERT_EQ(errors.load(), 0);
        EXPECT_EQ(JobStore(db).list().size(), 4u);
    }
}

TEST(Sha256, KnownVectors) {
    EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    Sha256 h;
    const std::string chunk(1000, 'a');
    for (int i = 0; i < 1000; ++i) h.update(chunk);
    EXPECT_EQ(h.finish_hex(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, IncrementalMatchesOneShotAtBlockBoundaries) {
    std::string data;
    for (int i = 0; i < 300; ++i) data.push_back(static_cast<char>(i * 7 + 3));
    for (std::size_t len : {0u, 1u, 55u, 56u, 57u, 63u, 64u, 65u, 119u, 128u, 300u}) {
        const std::string msg = data.substr(0, len);
        for (std::size_t split : {std::size_t{1}, std::size_t{13}, std::size_t{64}}) {
            Sha256 h;
            for (std::size_t i = 0; i < msg.size(); i += split) h.update(msg.substr(i, split));
            EXPECT_EQ(h.finish_hex(), sha256_hex(msg)) << "len " << len << " split " << split;
        }
    }
}

TEST(Files, Sha256FileAndAtomicWrite) {
    TempDir dir;
    const fs::path target = dir.path / "out.bin";
    std::string bytes(200000, '\0');
    for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i % 251);
    write_file_atomically(target, bytes);
    EXPECT_EQ(slurp(target), bytes);
    EXPECT_EQ(sha256_file(target), sha256_hex(bytes));
    write_file_atomically(target, "abc");  // replaces the old content
    EXPECT_EQ(slurp(target), "abc");
    EXPECT_EQ(sha256_file(target),
              "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    std::size_t entries = 0;
    for (const auto& e : fs::directory_iterator(dir.path)) {
        ++entries;
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    }
    EXPECT_EQ(entries, 1u);
    EXPECT_THROW(write_file_atomically(dir.path / "missing" / "x", "x"), StoreError);
    EXPECT_THROW(sha256_file(dir.path / "nope"), StoreError);
}

TEST(Util, TimestampsAndUuids) {
    EXPECT_EQ(iso8601_from_unix_ms(0), "1970-01-01T00:00:00.000Z");
    EXPECT_EQ(iso8601_from_unix_ms(1797156930123), "2026-12-13T10:15:30.123Z");
    EXPECT_EQ(iso8601_from_unix_ms(-1), "1969-12-31T23:59:59.999Z");
    EXPECT_TRUE(has_shape(utc_now_iso8601(), "9999-99-99T99:99:99.999Z")) << utc_now_iso8601();
    std::set<std::string> seen;
    for (int i = 0; i < 1000; ++i) {
        const std::string u = new_uuid_v4();
        EXPECT_TRUE(has_shape(u, "xxxxxxxx-xxxx-4xxx-xxxx-xxxxxxxxxxxx")) << u;
        EXPECT_NE(std::string("89ab").find(u[19]), std::string::npos) << u;  // RFC 4122 variant
        seen.insert(u);
    }
    EXPECT_EQ(seen.size(), 1000u);
}
