#include "spa/io/npz.h"

#include <libdeflate.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <set>
#include <thread>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/io/read_budget.h"
#include "npy_header.h"

namespace spa::io {
namespace {

constexpr uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEocdSig = 0x06054b50,
                   kZip64EocdSig = 0x06064b50, kZip64LocatorSig = 0x07064b50;
constexpr uint32_t k32 = 0xFFFFFFFFu;
constexpr uint16_t k16 = 0xFFFFu;

uint16_t rd16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t rd32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t rd64(const uint8_t* p) { return rd32(p) | (static_cast<uint64_t>(rd32(p + 4)) << 32); }

void wr16(std::vector<uint8_t>& o, uint64_t v) {
  o.push_back(static_cast<uint8_t>(v & 0xff));
  o.push_back(static_cast<uint8_t>((v >> 8) & 0xff));
}
void wr32(std::vector<uint8_t>& o, uint64_t v) {
  wr16(o, v & 0xffff);
  wr16(o, (v >> 16) & 0xffff);
}
void wr64(std::vector<uint8_t>& o, uint64_t v) {
  wr32(o, v & 0xffffffffu);
  wr32(o, v >> 32);
}

// Reading uses libdeflate (inflate and CRC-32 about 2-3x zlib's speed on body-model members:
// BENCHMARKS "Start-up"); writing keeps zlib's streaming deflate.
uint32_t crc32_of(const uint8_t* data, size_t n) { return libdeflate_crc32(0, data, n); }

ByteBuffer inflate_raw(const uint8_t* src, size_t n, uint64_t expected, const std::string& what) {
  // DEFLATE cannot expand beyond ~1032:1; a larger declared size is a corrupt or hostile header.
  SPA_CHECK(expected <= static_cast<uint64_t>(n) * 1032 + 64,
            "{}: declared uncompressed size {} is impossible for {} compressed bytes (corrupt zip)", what, expected, n);
  ByteBuffer out(static_cast<size_t>(expected));
  std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> d(libdeflate_alloc_decompressor(),
                                                                                 libdeflate_free_decompressor);
  SPA_CHECK(d != nullptr, "{}: out of memory for a DEFLATE decompressor", what);
  size_t got = 0;
  const libdeflate_result rc = libdeflate_deflate_decompress(d.get(), src, n, out.data(), out.size(), &got);
  SPA_CHECK(rc != LIBDEFLATE_INSUFFICIENT_SPACE,
            "{}: corrupt DEFLATE data (stream longer than the declared size of {} bytes)", what, expected);
  SPA_CHECK(rc == LIBDEFLATE_SUCCESS, "{}: corrupt DEFLATE data (bad or truncated stream; {} bytes declared)", what,
            expected);
  SPA_CHECK(got == expected, "{}: inflated {} bytes, the zip directory declares {}", what, got, expected);
  return out;
}

std::vector<uint8_t> deflate_raw(const std::vector<uint8_t>& src) {
  z_stream zs{};
  SPA_CHECK(deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK,
            "zlib deflateInit2 failed");
  std::vector<uint8_t> out;
  size_t in_pos = 0;
  std::vector<uint8_t> buf(1 << 20);
  int rc = Z_OK;
  do {
    const size_t chunk = std::min<size_t>(src.size() - in_pos, 1u << 30);
    zs.next_in = const_cast<Bytef*>(src.data() + in_pos);
    zs.avail_in = static_cast<uInt>(chunk);
    const bool last = in_pos + chunk == src.size();
    do {
      zs.next_out = buf.data();
      zs.avail_out = static_cast<uInt>(buf.size());
      rc = deflate(&zs, last ? Z_FINISH : Z_NO_FLUSH);
      SPA_CHECK(rc != Z_STREAM_ERROR, "zlib deflate failed");
      out.insert(out.end(), buf.data(), buf.data() + (buf.size() - zs.avail_out));
    } while (zs.avail_out == 0);
    in_pos += chunk;
  } while (rc != Z_STREAM_END);
  deflateEnd(&zs);
  return out;
}

struct Entry {
  std::string name;
  uint16_t flags = 0, method = 0;
  uint32_t crc = 0;
  uint64_t comp = 0, uncomp = 0, local_offset = 0;
};

// Parses the ZIP64 extra field (id 0x0001) of a central-directory record: only the fields whose
// 32-bit value is 0xFFFFFFFF are present, in the order uncompressed, compressed, offset.
void apply_zip64_extra(const uint8_t* extra, size_t len, Entry& e, bool u32, bool c32, bool o32,
                       const std::string& what) {
  size_t p = 0;
  while (p + 4 <= len) {
    const uint16_t id = rd16(extra + p), sz = rd16(extra + p + 2);
    if (p + 4 + sz > len) break;  // malformed trailing padding; a needed ZIP64 field is then missing
    if (id == 0x0001) {
      const uint8_t* f = extra + p + 4;
      size_t q = 0;
      auto take = [&](uint64_t& v, const char* field) {
        SPA_CHECK(q + 8 <= sz, "{}: ZIP64 extra field lacks the {} (size {})", what, field, sz);
        v = rd64(f + q);
        q += 8;
      };
      if (u32) take(e.uncomp, "uncompressed size");
      if (c32) take(e.comp, "compressed size");
      if (o32) take(e.local_offset, "local header offset");
      return;
    }
    p += 4 + sz;
  }
  SPA_CHECK(!(u32 || c32 || o32), "{}: sizes are 0xFFFFFFFF but there is no ZIP64 extra field", what);
}

std::string member_key(const std::string& name) {
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) return name.substr(0, name.size() - 4);
  return name;
}

}  // namespace

NpzMap parse_npz(const uint8_t* bytes, size_t size, const std::string& name, std::vector<std::string>* skipped) {
  SPA_CHECK(size >= 22, "{}: not a zip/npz file ({} bytes; a zip needs at least 22); truncated?", name, size);
  // End of central directory: the last signature within the final 64 KiB + 22 bytes (comment).
  size_t eocd = std::string::npos;
  const size_t lo = size > 22 + 65535 ? size - 22 - 65535 : 0;
  for (size_t p = size - 22 + 1; p-- > lo;) {
    if (rd32(bytes + p) == kEocdSig && p + 22 + rd16(bytes + p + 20) <= size) {
      eocd = p;
      break;
    }
  }
  SPA_CHECK(eocd != std::string::npos,
            "{}: not a zip/npz file or truncated: no end-of-central-directory record found", name);
  uint64_t n_entries = rd16(bytes + eocd + 10);
  uint64_t cd_size = rd32(bytes + eocd + 12);
  uint64_t cd_offset = rd32(bytes + eocd + 16);
  SPA_CHECK(rd16(bytes + eocd + 4) == 0 && rd16(bytes + eocd + 6) == 0,
            "{}: multi-disk zip archives are not supported", name);
  if (eocd >= 20 && rd32(bytes + eocd - 20) == kZip64LocatorSig) {
    const uint64_t z64 = rd64(bytes + eocd - 20 + 8);
    SPA_CHECK(z64 <= size && size - z64 >= 56 && rd32(bytes + z64) == kZip64EocdSig,
              "{}: corrupt zip: the ZIP64 end-of-central-directory locator points to offset {}, where no ZIP64 "
              "record is (file has {} bytes)",
              name, z64, size);
    n_entries = rd64(bytes + z64 + 32);
    cd_size = rd64(bytes + z64 + 40);
    cd_offset = rd64(bytes + z64 + 48);
  } else {
    SPA_CHECK(n_entries != k16 && cd_offset != k32 && cd_size != k32,
              "{}: corrupt zip: ZIP64 sizes announced but no ZIP64 end-of-central-directory locator", name);
  }
  SPA_CHECK(cd_offset <= size && cd_size <= size - cd_offset,
            "{}: truncated zip: central directory at offset {} (+{} bytes) lies beyond the file's {} bytes", name,
            cd_offset, cd_size, size);
  SPA_CHECK(n_entries <= cd_size / 46, "{}: corrupt zip: {} entries cannot fit in a {}-byte central directory",
            name, n_entries, cd_size);

  // Pass 1 (serial): read the directory and check each member's headers, stopping at the first
  // error. Pass 2: inflate and CRC-check the members before it in parallel (issue #23: a body
  // model's members are 10-120 MB each). Pass 3 (serial, in directory order): parse them; the
  // first error in directory order is the one thrown, as when everything ran in one loop.
  struct Member {
    Entry e;
    std::string what;
    const uint8_t* src = nullptr;
    ByteBuffer raw;
    std::exception_ptr error;
  };
  std::vector<Member> members;
  std::exception_ptr header_error;
  // Members cannot legitimately inflate to more than DEFLATE's 1032:1 of the whole file (guards
  // against overlapping members that re-inflate the same data); each is held twice at most
  // (inflated, then decoded): kNpzBudget = 2 x 1032 per byte.
  ReadMeter meter(kNpzBudget, name, static_cast<int64_t>(size));
  size_t p = static_cast<size_t>(cd_offset);
  const size_t cd_end = static_cast<size_t>(cd_offset + cd_size);
  try {
    for (uint64_t i = 0; i < n_entries; ++i) {
      SPA_CHECK(p + 46 <= cd_end && rd32(bytes + p) == kCentralSig,
                "{}: corrupt zip: central directory entry {} of {} missing at offset {}", name, i, n_entries, p);
      Entry e;
      e.flags = rd16(bytes + p + 8);
      e.method = rd16(bytes + p + 10);
      e.crc = rd32(bytes + p + 16);
      e.comp = rd32(bytes + p + 20);
      e.uncomp = rd32(bytes + p + 24);
      const size_t nlen = rd16(bytes + p + 28), xlen = rd16(bytes + p + 30), clen = rd16(bytes + p + 32);
      e.local_offset = rd32(bytes + p + 42);
      SPA_CHECK(p + 46 + nlen + xlen + clen <= cd_end, "{}: corrupt zip: central directory entry {} is truncated",
                name, i);
      e.name.assign(reinterpret_cast<const char*>(bytes + p + 46), nlen);
      const std::string what = name + ":" + e.name;
      apply_zip64_extra(bytes + p + 46 + nlen, xlen, e, e.uncomp == k32, e.comp == k32, e.local_offset == k32, what);
      p += 46 + nlen + xlen + clen;

      if (!e.name.empty() && e.name.back() == '/') continue;  // directory entry
      SPA_CHECK(!(e.flags & 1), "{}: member is encrypted; encrypted zip archives are not supported", what);
      SPA_CHECK(e.method == 0 || e.method == 8,
                "{}: unsupported compression method {} (expected 0 = STORED or 8 = DEFLATE)", what, e.method);
      // Local header: only its name and extra lengths matter (numpy writes 0xFFFFFFFF sizes there
      // and the true ones in the central directory).
      SPA_CHECK(e.local_offset <= size && size - e.local_offset >= 30 && rd32(bytes + e.local_offset) == kLocalSig,
                "{}: truncated or corrupt zip: no local file header at offset {} (file has {} bytes)", what,
                e.local_offset, size);
      const uint8_t* lh = bytes + e.local_offset;
      const uint64_t data_start = e.local_offset + 30 + rd16(lh + 26) + rd16(lh + 28);
      SPA_CHECK(data_start <= size && e.comp <= size - data_start,
                "{}: truncated zip: member data needs {} bytes at offset {}, file has {} bytes", what, e.comp,
                data_start, size);
      meter.charge(e.uncomp, 2, ("inflating and decoding member '" + e.name + "'").c_str());
      SPA_CHECK(e.method != 0 || e.comp == e.uncomp,
                "{}: STORED member with compressed size {} != uncompressed size {}", what, e.comp, e.uncomp);
      members.push_back({std::move(e), what, bytes + data_start, {}, nullptr});
    }
  } catch (...) {
    header_error = std::current_exception();
  }

  auto unpack = [](Member& m) {
    try {
      if (m.e.method == 0)
        m.raw.assign(m.src, m.src + m.e.comp);
      else
        m.raw = inflate_raw(m.src, static_cast<size_t>(m.e.comp), m.e.uncomp, m.what);
      const uint32_t crc = crc32_of(m.raw.data(), m.raw.size());
      SPA_CHECK(crc == m.e.crc, "{}: bad CRC-32: data has {:08x}, the zip directory says {:08x} (corrupt file)",
                m.what, crc, m.e.crc);
    } catch (...) {
      m.error = std::current_exception();
    }
  };
  // Largest first onto min(cores, members) threads; small archives stay on this thread.
  uint64_t total_uncomp = 0;
  for (const Member& m : members) total_uncomp += m.e.uncomp;
  const size_t threads = std::min<size_t>(std::max(1u, std::thread::hardware_concurrency()), members.size());
  if (threads > 1 && total_uncomp >= (8u << 20)) {
    std::vector<size_t> order(members.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return members[a].e.uncomp > members[b].e.uncomp; });
    std::atomic<size_t> next{0};
    auto worker = [&] {
      for (size_t k; (k = next.fetch_add(1)) < order.size();) unpack(members[order[k]]);
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  } else {
    for (Member& m : members) unpack(m);
  }

  NpzMap out;
  std::set<std::string> seen;
  for (Member& m : members) {
    if (m.error) std::rethrow_exception(m.error);
    const Entry& e = m.e;
    const std::string& what = m.what;
    ByteBuffer raw = std::move(m.raw);  // becomes the array's data (or is freed here)
    const std::string key = member_key(e.name);
    SPA_CHECK(seen.insert(key).second, "{}: duplicate member '{}'", name, e.name);
    if (raw.size() < 6 || std::memcmp(raw.data(), "\x93NUMPY", 6) != 0) {
      SPA_CHECK(e.name.size() <= 4 || e.name.compare(e.name.size() - 4, 4, ".npy") != 0,
                "{}: member is not a .npy array (bad magic)", what);
      log::info("{}: skipping member '{}' (not a .npy array)", name, e.name);
      if (skipped) skipped->push_back(key);
      continue;
    }
    NpyArray a = parse_npy_owned(std::move(raw), what);
    if (a.is_object()) {
      log::info("{}: skipping object array '{}' (shape {}; pickled Python objects are not loaded)", name, key,
                a.shape_str());
      if (skipped) skipped->push_back(key);
      continue;
    }
    out.emplace(key, std::move(a));
  }
  if (header_error) std::rethrow_exception(header_error);
  return out;
}

NpzMap read_npz(const fs::path& path, std::vector<std::string>* skipped) {
  const auto bytes = read_file_bytes(path);
  return parse_npz(bytes.data(), bytes.size(), path.string(), skipped);
}

std::vector<uint8_t> serialize_npz(const NpzMap& arrays, const NpzWriteOptions& options) {
  struct Written {
    std::string name;
    uint16_t method;
    uint32_t crc;
    uint64_t comp, uncomp, offset;
    uint16_t flags = 0;
  };
  std::vector<uint8_t> out;
  std::vector<Written> entries;
  constexpr uint16_t kDosTime = 0, kDosDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01 00:00
  for (const auto& [key, array] : arrays) {
    SPA_CHECK(!key.empty() && key.size() < 60000, "write_npz: invalid key '{}'", key);
    const std::vector<uint8_t> raw = serialize_npy(array);
    Written w{key + ".npy", static_cast<uint16_t>(options.compress ? 8 : 0), crc32_of(raw.data(), raw.size()), 0,
              raw.size(), out.size()};
    std::vector<uint8_t> packed = options.compress ? deflate_raw(raw) : std::vector<uint8_t>();
    const std::vector<uint8_t>& payload = options.compress ? packed : raw;
    w.comp = payload.size();
    const bool zip64 = options.force_zip64 || w.comp >= k32 || w.uncomp >= k32;
    w.flags = std::any_of(w.name.begin(), w.name.end(), [](char c) { return static_cast<unsigned char>(c) >= 0x80; })
                  ? 0x800  // UTF-8 name
                  : 0;
    wr32(out, kLocalSig);
    wr16(out, zip64 ? 45 : 20);
    wr16(out, w.flags);
    wr16(out, w.method);
    wr16(out, kDosTime);
    wr16(out, kDosDate);
    wr32(out, w.crc);
    wr32(out, zip64 ? k32 : w.comp);
    wr32(out, zip64 ? k32 : w.uncomp);
    wr16(out, w.name.size());
    wr16(out, zip64 ? 20 : 0);
    out.insert(out.end(), w.name.begin(), w.name.end());
    if (zip64) {
      wr16(out, 0x0001);
      wr16(out, 16);
      wr64(out, w.uncomp);
      wr64(out, w.comp);
    }
    out.insert(out.end(), payload.begin(), payload.end());
    entries.push_back(w);
  }
  const uint64_t cd_offset = out.size();
  for (const Written& w : entries) {
    const bool u64 = options.force_zip64 || w.uncomp >= k32, c64 = options.force_zip64 || w.comp >= k32,
               o64 = options.force_zip64 || w.offset >= k32;
    const uint16_t xlen = static_cast<uint16_t>((u64 || c64 || o64) ? 4 + 8 * (u64 + c64 + o64) : 0);
    wr32(out, kCentralSig);
    wr16(out, (3 << 8) | 45);  // made by: Unix, spec 4.5
    wr16(out, xlen ? 45 : 20);
    wr16(out, w.flags);
    wr16(out, w.method);
    wr16(out, kDosTime);
    wr16(out, kDosDate);
    wr32(out, w.crc);
    wr32(out, c64 ? k32 : w.comp);
    wr32(out, u64 ? k32 : w.uncomp);
    wr16(out, w.name.size());
    wr16(out, xlen);
    wr16(out, 0);            // comment
    wr16(out, 0);            // disk
    wr16(out, 0);            // internal attributes
    wr32(out, 0644u << 16);  // external attributes: -rw-r--r--
    wr32(out, o64 ? k32 : w.offset);
    out.insert(out.end(), w.name.begin(), w.name.end());
    if (xlen) {
      wr16(out, 0x0001);
      wr16(out, xlen - 4);
      if (u64) wr64(out, w.uncomp);
      if (c64) wr64(out, w.comp);
      if (o64) wr64(out, w.offset);
    }
  }
  const uint64_t cd_size = out.size() - cd_offset;
  const bool z64 = options.force_zip64 || entries.size() >= k16 || cd_offset >= k32 || cd_size >= k32;
  if (z64) {
    const uint64_t rec = out.size();
    wr32(out, kZip64EocdSig);
    wr64(out, 44);
    wr16(out, (3 << 8) | 45);
    wr16(out, 45);
    wr32(out, 0);
    wr32(out, 0);
    wr64(out, entries.size());
    wr64(out, entries.size());
    wr64(out, cd_size);
    wr64(out, cd_offset);
    wr32(out, kZip64LocatorSig);
    wr32(out, 0);
    wr64(out, rec);
    wr32(out, 1);
  }
  wr32(out, kEocdSig);
  wr16(out, 0);
  wr16(out, 0);
  wr16(out, z64 ? k16 : entries.size());
  wr16(out, z64 ? k16 : entries.size());
  wr32(out, z64 ? k32 : cd_size);
  wr32(out, z64 ? k32 : cd_offset);
  wr16(out, 0);
  return out;
}

void write_npz(const fs::path& path, const NpzMap& arrays, const NpzWriteOptions& options) {
  const auto bytes = serialize_npz(arrays, options);
  write_bytes_atomic(path, bytes.data(), bytes.size());
}

void write_npz(const fs::path& path, const NpzMap& arrays, bool compress) {
  NpzWriteOptions o;
  o.compress = compress;
  write_npz(path, arrays, o);
}

}  // namespace spa::io
