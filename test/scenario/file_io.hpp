// file_io.hpp - whole-file read and write for the scenario tests that drive the CLI or
// hand it files (logs, captured stderr, expected outputs).
#pragma once
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

// the file's bytes ("" when it cannot be read)
inline std::string read_file(const std::string &path)
{
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

// s as the file's whole content; false when it cannot be written completely
inline bool write_file(const std::string &path, const std::string &s)
{
    std::FILE *f = std::fopen(path.c_str(), "wb");
    if (!f) return false;
    bool ok = std::fwrite(s.data(), 1, s.size(), f) == s.size();
    return std::fclose(f) == 0 && ok;
}
