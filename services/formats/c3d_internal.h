// The parameter section of a C3D file: records of groups and parameters, parsed with the guards
// broken writers need and serialised for the writer. Shared by c3d_reader.cc and c3d_writer.cc.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "services/formats/c3d.h"
#include "services/formats/c3d_codec.h"

namespace mocap::formats::internal {

// Where the records of a parameter section lie in the file.
struct ParameterSpan {
  size_t begin = 0;          // byte of the first record (section start + 4)
  size_t declared_end = 0;   // end of the blocks the section header declares
  size_t end = 0;            // the hard limit: the next section or the end of the file
};

// Parses the records in `bytes[span.begin, span.end)` into groups. Records that cannot be
// trusted are skipped with a warning naming `source` and the byte offset; the parse never reads
// outside the span.
std::vector<C3dGroup> ParseParameterRecords(std::span<const uint8_t> bytes, const ParameterSpan& span,
                                            const C3dCodec& codec, const std::string& source,
                                            std::vector<std::string>* warnings);

// The records of `groups` (groups numbered 1.. in order, each followed by its parameters), the
// last record's offset 0. Fails on a name, description, dimension or record too big for C3D.
Result<std::vector<uint8_t>> SerializeParameterRecords(const std::vector<C3dGroup>& groups,
                                                       const C3dCodec& codec);

// Trims blanks and NULs at both ends.
std::string TrimC3dString(std::string_view text);

// ASCII case-insensitive equality.
bool EqualsIgnoreCase(std::string_view a, std::string_view b);

}  // namespace mocap::formats::internal
