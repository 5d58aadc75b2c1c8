#include "photon/map_file.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

#include "core/digest.h"
#include "core/image_io.h"

namespace caustic {

namespace {

constexpr char kMagic[8] = {'C', 'A', 'U', 'S', 'T', 'M', 'A', 'P'};

struct Writer {
  std::vector<unsigned char> out;
  template <typename T>
  void put(T v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    out.insert(out.end(), p, p + sizeof v);
  }
};

struct Reader {
  const unsigned char* p;
  template <typename T>
  T get() {
    T v;
    std::memcpy(&v, p, sizeof v);
    p += sizeof v;
    return v;
  }
};

/// Bytes of the header after the magic and version, up to and including the header checksum.
constexpr size_t kHeaderBody = 8 + 4 + 4 + 8 + 4 + 4 + 4 + 8 + 8 + 3 * 3 * 8 + 8 + 8;
constexpr size_t kHeaderBytes = sizeof kMagic + 4 + kHeaderBody;

uint64_t payload_checksum(const MapFile& m) {
  Fnv64 h;
  for (const PhotonSet* s : {&m.global, &m.caustic, &m.shadow})
    h.bytes(s->photons.data(), s->photons.size() * sizeof(Photon));
  return h.digest();
}

}  // namespace

uint64_t write_map_file(const std::string& path, const MapFile& m) {
  const uint64_t payload = payload_checksum(m);
  Writer w;
  w.out.insert(w.out.end(), kMagic, kMagic + sizeof kMagic);
  w.put(kMapFileVersion);
  w.put(m.scene);
  w.put(static_cast<uint32_t>(sizeof(Photon)));
  w.put(static_cast<uint32_t>(m.shoot.sampler));
  w.put(m.shoot.seed);
  w.put(static_cast<int32_t>(m.shoot.max_depth));
  w.put(static_cast<uint32_t>(m.shoot.termination));
  w.put(m.shoot.fractional_threshold);
  w.put(m.shoot.max_stored_per_path);
  w.put(m.shoot.max_emitted);
  for (uint64_t t : {m.shoot.global_photons, m.shoot.caustic_photons, m.shoot.shadow_photons})
    w.put(t);
  for (const PhotonSet* s : {&m.global, &m.caustic, &m.shadow}) w.put(s->emitted);
  for (const PhotonSet* s : {&m.global, &m.caustic, &m.shadow})
    w.put(static_cast<uint64_t>(s->photons.size()));
  w.put(payload);
  Fnv64 h;
  h.bytes(w.out.data(), w.out.size());
  w.put(h.digest());
  if (w.out.size() != kHeaderBytes) throw std::logic_error("map file header size");
  write_file_atomic(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(w.out.data()),
            static_cast<std::streamsize>(w.out.size()));
    for (const PhotonSet* s : {&m.global, &m.caustic, &m.shadow})
      f.write(reinterpret_cast<const char*>(s->photons.data()),
              static_cast<std::streamsize>(s->photons.size() * sizeof(Photon)));
    f.close();
    if (!f) throw std::runtime_error("cannot write the photons");
  });
  return payload;
}

namespace {

std::runtime_error map_error(const std::string& path, const std::string& why) {
  return std::runtime_error(path + ": " + why);
}

/// The header of map file `f`, checked: magic, format version, length and checksum.
std::vector<unsigned char> read_header(std::ifstream& f, const std::string& path) {
  std::vector<unsigned char> head(kHeaderBytes);
  f.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  const size_t got = static_cast<size_t>(f.gcount());
  if (got < sizeof kMagic + 4 || std::memcmp(head.data(), kMagic, sizeof kMagic) != 0)
    throw map_error(path, "not a caustic photon-map file (written by caustic maps --save)");
  Reader r{head.data() + sizeof kMagic};
  const auto version = r.get<uint32_t>();
  if (version != kMapFileVersion)
    throw map_error(path, "photon-map file of format version " + std::to_string(version) +
                              "; this caustic reads version " + std::to_string(kMapFileVersion) +
                              " (shoot the maps again)");
  if (got < kHeaderBytes)
    throw map_error(path, "truncated photon-map file (its header is incomplete)");
  Fnv64 h;
  h.bytes(head.data(), kHeaderBytes - 8);
  uint64_t stored_header_sum;
  std::memcpy(&stored_header_sum, head.data() + kHeaderBytes - 8, 8);
  if (h.digest() != stored_header_sum)
    throw map_error(path, "corrupt photon-map file (header checksum)");
  return head;
}

/// What a checked header says: the maps without their photons, each map's photon count and
/// the photons' checksum.
struct MapHeader {
  MapFile maps;
  uint64_t counts[3] = {0, 0, 0};
  uint64_t payload = 0;
};

MapHeader parse_header(const std::vector<unsigned char>& head, const std::string& path) {
  Reader r{head.data() + sizeof kMagic + 4};
  MapHeader hd;
  MapFile& m = hd.maps;
  m.scene = r.get<uint64_t>();
  if (r.get<uint32_t>() != sizeof(Photon))
    throw map_error(path, "photon-map file with another photon record size");
  m.shoot.sampler = static_cast<SamplerKind>(r.get<uint32_t>());
  m.shoot.seed = r.get<uint64_t>();
  m.shoot.max_depth = r.get<int32_t>();
  m.shoot.termination = static_cast<Termination>(r.get<uint32_t>());
  m.shoot.fractional_threshold = r.get<float>();
  m.shoot.max_stored_per_path = r.get<double>();
  m.shoot.max_emitted = r.get<uint64_t>();
  m.shoot.global_photons = r.get<uint64_t>();
  m.shoot.caustic_photons = r.get<uint64_t>();
  m.shoot.shadow_photons = r.get<uint64_t>();
  for (PhotonSet* s : {&m.global, &m.caustic, &m.shadow}) s->emitted = r.get<uint64_t>();
  for (uint64_t& c : hd.counts) {
    c = r.get<uint64_t>();
    if (c > kMaxPhotonTarget * 2) throw map_error(path, "corrupt photon-map file (photon count)");
  }
  hd.payload = r.get<uint64_t>();
  return hd;
}

/// The file must hold exactly the header and `total` photons.
void check_file_size(const std::string& path, uint64_t total) {
  const uint64_t want = kHeaderBytes + total * sizeof(Photon);
  const uint64_t size = std::filesystem::file_size(path);
  if (size < want)
    throw map_error(path, "truncated photon-map file (" + std::to_string(size) + " of " +
                              std::to_string(want) + " bytes)");
  if (size > want)
    throw map_error(path, "corrupt photon-map file (" + std::to_string(size - want) +
                              " bytes after the photons)");
}

}  // namespace

MapFile read_map_file(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw map_error(path, "no such photon-map file");
  std::ifstream f(path, std::ios::binary);
  MapHeader hd = parse_header(read_header(f, path), path);
  MapFile m = std::move(hd.maps);
  check_file_size(path, hd.counts[0] + hd.counts[1] + hd.counts[2]);
  PhotonSet* sets[3] = {&m.global, &m.caustic, &m.shadow};
  for (int i = 0; i < 3; ++i) {
    sets[i]->photons.resize(hd.counts[i]);
    f.read(reinterpret_cast<char*>(sets[i]->photons.data()),
           static_cast<std::streamsize>(hd.counts[i] * sizeof(Photon)));
  }
  if (!f) throw map_error(path, "truncated photon-map file (read failed)");
  m.checksum = payload_checksum(m);
  if (m.checksum != hd.payload) throw map_error(path, "corrupt photon-map file (photon checksum)");
  return m;
}

}  // namespace caustic
