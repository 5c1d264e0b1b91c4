// NumPy .npz archives (numpy.savez / savez_compressed): a ZIP file of .npy members. The reader
// walks the central directory (ZIP64 included: numpy writes ZIP64 extra fields and 0xFFFFFFFF
// sizes in local headers), inflates STORED or DEFLATE members with zlib and checks each CRC-32.
// Object arrays (pickled, descr "|O") are skipped and reported instead of failing the file.
// Budget (read_budget.h, kNpzBudget): 2064 x input + 1 MiB, i.e. members may inflate by
// DEFLATE's 1032:1 at most (of the whole archive, so overlapping members cannot re-inflate the
// same data), each held twice (inflated, decoded); checked before inflating; time linear in it.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "spa/io/npy.h"

namespace spa::io {

using NpzMap = std::map<std::string, NpyArray>;  // key: member name without ".npy"

// Reads every member of `path`. Object arrays are not decoded: their keys are appended to
// `skipped` (if given) and noted with log::info. Throws spa::Error naming the file and member for
// a truncated or corrupt archive, bad CRC, encrypted or unsupported compression, or a bad .npy.
NpzMap read_npz(const fs::path& path, std::vector<std::string>* skipped = nullptr);
NpzMap parse_npz(const uint8_t* bytes, size_t size, const std::string& name,
                 std::vector<std::string>* skipped = nullptr);

struct NpzWriteOptions {
  bool compress = true;      // DEFLATE (savez_compressed) or STORED (savez)
  bool force_zip64 = false;  // ZIP64 extra fields even for small members (as numpy writes them)
};

// Writes `arrays` as `path` (atomic); members are named "<key>.npy", loadable by numpy.load.
void write_npz(const fs::path& path, const NpzMap& arrays, bool compress = true);
void write_npz(const fs::path& path, const NpzMap& arrays, const NpzWriteOptions& options);
std::vector<uint8_t> serialize_npz(const NpzMap& arrays, const NpzWriteOptions& options = {});

}  // namespace spa::io
