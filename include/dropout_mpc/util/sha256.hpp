#pragma once
/// @file sha256.hpp
/// SHA-256 (FIPS 180-4) of a byte string, as lowercase hex; matches `sha256sum`.
#include <string>

namespace dmpc {
std::string sha256_hex(const std::string& data);
}
