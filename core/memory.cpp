#include "core/memory.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace caustic {

std::optional<uint64_t> available_memory_bytes() {
  std::optional<uint64_t> bytes;
  std::ifstream meminfo("/proc/meminfo");
  for (std::string line; std::getline(meminfo, line);) {
    unsigned long long kb = 0;
    if (std::sscanf(line.c_str(), "MemAvailable: %llu kB", &kb) == 1) {
      bytes = static_cast<uint64_t>(kb) * 1024;
      break;
    }
  }
  if (const char* limit = std::getenv("CAUSTIC_MEMORY_LIMIT")) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(limit, &end, 10);
    if (end != limit && *end == 0 && (!bytes || v < *bytes)) bytes = v;
  }
  return bytes;
}

std::string bytes_text(uint64_t bytes) {
  char buf[32];
  const double b = static_cast<double>(bytes);
  if (b >= 1e9)
    std::snprintf(buf, sizeof buf, "%.1f GB", b / 1e9);
  else if (b >= 1e6)
    std::snprintf(buf, sizeof buf, "%.0f MB", b / 1e6);
  else
    std::snprintf(buf, sizeof buf, "%.0f kB", b / 1e3);
  return buf;
}

}  // namespace caustic
