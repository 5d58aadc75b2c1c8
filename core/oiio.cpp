#include "core/oiio.h"

#include <dlfcn.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <stdexcept>

namespace caustic {

namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_loaded{false};

/// Where the plugin may be: beside the executable (the build tree), in ../lib/caustic (an
/// install), and in the build tree the binary was configured in (test executables).
std::vector<fs::path> plugin_candidates() {
  const char* kName = "libcaustic_oiio.so";
  std::vector<fs::path> out;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    out.push_back(exe.parent_path() / kName);
    out.push_back(exe.parent_path().parent_path() / "lib/caustic" / kName);
  }
#ifdef CAUSTIC_OIIO_PLUGIN
  out.push_back(CAUSTIC_OIIO_PLUGIN);
#endif
  return out;
}

const OiioApi* open_plugin() {
  std::string tried, why;
  for (const fs::path& p : plugin_candidates()) {
    tried += (tried.empty() ? "" : ", ") + p.string();
    std::error_code ec;
    if (!fs::exists(p, ec)) continue;
    void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      why = dlerror();
      continue;
    }
    using Entry = const OiioApi* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, "caustic_oiio_api"));
    const OiioApi* api = entry ? entry() : nullptr;
    if (!api || api->abi != OiioApi::kAbi) {
      why = p.string() + " is not this build's OpenImageIO plugin";
      continue;
    }
    g_loaded = true;
    return api;
  }
  throw std::runtime_error("the OpenImageIO plugin cannot be loaded (" +
                           (why.empty() ? "looked for " + tried : why) + ")");
}

}  // namespace

const OiioApi& oiio() {
  static std::once_flag once;
  static const OiioApi* api = nullptr;
  static std::string error;
  std::call_once(once, [] {
    try {
      api = open_plugin();
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  if (!api) throw std::runtime_error(error);
  return *api;
}

bool oiio_loaded() { return g_loaded; }

}  // namespace caustic
