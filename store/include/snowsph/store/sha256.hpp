#pragma once
// Small self-contained SHA-256 (FIPS 180-4), so artifact checksums need no OpenSSL.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace snowsph::store {

class Sha256 {
public:
    Sha256() { reset(); }
    void reset();
    void update(const void* data, std::size_t size);
    void update(std::string_view data) { update(data.data(), data.size()); }
    // Finishes the digest; call reset() before reusing the object.
    std::array<std::uint8_t, 32> finish();
    std::string finish_hex();  // lower-case, 64 characters

private:
    void compress(const std::uint8_t* block);
    std::array<std::uint32_t, 8> h_{};
    std::array<std::uint8_t, 64> buffer_{};
    std::size_t buffer_len_ = 0;
    std::uint64_t total_len_ = 0;
};

std::string sha256_hex(std::string_view data);
// Streams the file; throws StoreError if it cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace snowsph::store
