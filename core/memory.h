// The memory a job may use: what the machine has available, so that a render too large for it
// fails at once with one line naming what it would need, instead of swapping or being killed
// hours in.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace caustic {

/// Bytes available to this process: Linux's MemAvailable (/proc/meminfo), or the environment
/// variable CAUSTIC_MEMORY_LIMIT (bytes) when it is set and smaller. nullopt when neither is
/// known.
std::optional<uint64_t> available_memory_bytes();

/// "21.5 GB", "310 MB", "12 kB".
std::string bytes_text(uint64_t bytes);

}  // namespace caustic
