#pragma once
/// @file fileio.hpp
/// Whole-file reads and atomic writes (temporary file + fsync + rename), so that a result on disk
/// is either complete or absent.
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace dmpc {

/// Reads a whole file; throws InputError "<path>: cannot read file" when it cannot.
std::string read_file(const std::string& path);

/// Parses a JSON file; throws InputError naming the file, line and column on a syntax error.
nlohmann::json read_json_file(const std::string& path);

/// Parses JSON text; errors name `origin` as read_json_file names the file.
nlohmann::json parse_json_text(const std::string& text, const std::string& origin);

/// Writes `content` to `path` atomically: writes `path.tmp.<pid>`, flushes, renames.
/// Throws RuntimeFailure naming the path when the write fails (full disk, no permission).
void write_file_atomic(const std::string& path, const std::string& content);

/// Creates a directory and its parents; throws RuntimeFailure when it cannot.
void make_directories(const std::string& path);

}  // namespace dmpc
