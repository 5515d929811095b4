#pragma once
// A private temporary directory per test, removed again on destruction.
#include <filesystem>
#include <string>
#include <system_error>

#include "snowsph/store/util.hpp"

namespace snowsph::store::testing {

struct TempDir {
    std::filesystem::path path;
    TempDir()
        : path(std::filesystem::temp_directory_path() /
               ("snowsph-store-test-" + snowsph::store::new_uuid_v4())) {
        std::filesystem::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;  // never throw from a destructor; a leftover dir is harmless
        std::filesystem::remove_all(path, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    std::string file(const std::string& name) const { return (path / name).string(); }
};

}  // namespace snowsph::store::testing
