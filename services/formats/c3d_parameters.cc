// Parameters and groups: typed views, constructors, and the record format of the parameter section.
#include <algorithm>
#include <cctype>
#include <map>
#include <optional>

#include "services/formats/c3d_internal.h"

namespace mocap::formats {
namespace internal {

std::string TrimC3dString(std::string_view text) {
  auto blank = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
  size_t b = 0, e = text.size();
  while (b < e && blank(text[b])) ++b;
  while (e > b && blank(text[e - 1])) --e;
  return std::string(text.substr(b, e - b));
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::toupper(static_cast<unsigned char>(a[i])) != std::toupper(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

namespace {

int TypeSize(C3dType type) { return std::abs(static_cast<int>(type)); }

bool ValidType(int8_t type) { return type == -1 || type == 1 || type == 2 || type == 4; }

// A name the specification allows (A-Z 0-9 _) plus what real writers add (lower case, blanks,
// punctuation): any printable ASCII. Garbage records (bad_parameter_section.c3d) fail this.
bool PrintableName(std::span<const uint8_t> name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](uint8_t c) { return c >= 0x20 && c < 0x7f; });
}

std::string At(const std::string& source, size_t offset) {
  return source + ": parameter section, byte " + std::to_string(offset) + ": ";
}

// Converts one parameter's data from the file's encoding to the canonical one.
std::vector<uint8_t> ToCanonical(std::span<const uint8_t> raw, C3dType type, const C3dCodec& codec) {
  std::vector<uint8_t> out(raw.begin(), raw.end());
  const C3dCodec& canonical = CanonicalCodec();
  if (type == C3dType::kInt16) {
    for (size_t i = 0; i + 2 <= raw.size(); i += 2) canonical.PutU16(&out[i], codec.U16(&raw[i]));
  } else if (type == C3dType::kFloat) {
    for (size_t i = 0; i + 4 <= raw.size(); i += 4) canonical.PutF32(&out[i], codec.F32(&raw[i]));
  }
  return out;
}

void FromCanonical(const std::vector<uint8_t>& data, C3dType type, const C3dCodec& codec,
                   uint8_t* out) {
  const C3dCodec& canonical = CanonicalCodec();
  if (type == C3dType::kInt16) {
    for (size_t i = 0; i + 2 <= data.size(); i += 2) codec.PutU16(out + i, canonical.U16(&data[i]));
  } else if (type == C3dType::kFloat) {
    for (size_t i = 0; i + 4 <= data.size(); i += 4) codec.PutF32(out + i, canonical.F32(&data[i]));
  } else {
    std::copy(data.begin(), data.end(), out);
  }
}

// Whether a record, or the zero byte that ends the records, can start at `pos`.
bool PlausibleRecordStart(std::span<const uint8_t> bytes, size_t pos, size_t end) {
  if (pos == end) return true;
  if (pos > end || pos + 2 > end) return false;
  const int8_t name_length = static_cast<int8_t>(bytes[pos]);
  if (name_length == 0) return true;
  const size_t n = static_cast<size_t>(std::abs(static_cast<int>(name_length)));
  return bytes[pos + 1] != 0 && pos + 4 + n <= end && PrintableName(bytes.subspan(pos + 2, n));
}

// The end of a record computed from its own fields (after the description), ignoring the offset.
std::optional<size_t> NaturalRecordEnd(std::span<const uint8_t> bytes, size_t q, bool group, size_t end) {
  if (!group) {
    if (q + 2 > end) return std::nullopt;
    const int8_t type = static_cast<int8_t>(bytes[q]);
    const size_t dims = bytes[q + 1];
    if (!ValidType(type) || dims > 7 || q + 2 + dims > end) return std::nullopt;
    size_t count = 1;
    for (size_t d = 0; d < dims; ++d) count *= bytes[q + 2 + d];
    q += 2 + dims + count * static_cast<size_t>(std::abs(type));
  }
  if (q + 1 > end) return std::nullopt;
  return q + 1 + bytes[q];
}

// A parameter record that arrived before (or without) its group record.
struct PendingParameter {
  int group_id;
  C3dParameter parameter;
};

// Parses the type, dimensions, data and description of a parameter in [q, record_end).
// Returns false (with a warning) when the record cannot hold them.
bool ParseParameterBody(std::span<const uint8_t> bytes, size_t q, size_t record_end,
                        const C3dCodec& codec, const std::string& where, const std::string& name,
                        C3dParameter* parameter, std::vector<std::string>* warnings) {
  if (q + 2 > record_end) {
    warnings->push_back(where + name + " is cut off before its type and dimensions; skipped");
    return false;
  }
  const int8_t type = static_cast<int8_t>(bytes[q]);
  const int dims = bytes[q + 1];
  if (!ValidType(type) || dims > 7) {
    warnings->push_back(where + name + " has type " + std::to_string(type) + " and " +
                        std::to_string(dims) + " dimensions, not a valid parameter; skipped");
    return false;
  }
  parameter->type = static_cast<C3dType>(type);
  q += 2;
  if (q + dims > record_end) {
    warnings->push_back(where + name + " is cut off inside its dimensions; skipped");
    return false;
  }
  parameter->dimensions.assign(bytes.begin() + q, bytes.begin() + q + dims);
  q += dims;
  const size_t length = parameter->ElementCount() * TypeSize(parameter->type);
  if (q + length > record_end) {
    warnings->push_back(where + name + ": its " + std::to_string(length) +
                        " bytes of data run past the end of the record at byte " +
                        std::to_string(record_end) + "; skipped");
    return false;
  }
  parameter->data = ToCanonical(bytes.subspan(q, length), parameter->type, codec);
  q += length;
  if (q >= record_end) {
    // OptiTrack writes no description-length byte after POINT:LABELS (BTK mocap36.c3d).
    warnings->push_back(where + name + " has no description-length byte");
    return true;
  }
  size_t desc_length = bytes[q++];
  if (q + desc_length > record_end) {
    warnings->push_back(where + name + ": its description runs past the record; cut");
    desc_length = record_end - q;
  }
  parameter->description.assign(reinterpret_cast<const char*>(&bytes[q]), desc_length);
  return true;
}

}  // namespace

std::vector<C3dGroup> ParseParameterRecords(std::span<const uint8_t> bytes, const ParameterSpan& span,
                                            const C3dCodec& codec, const std::string& source,
                                            std::vector<std::string>* warnings) {
  std::vector<C3dGroup> groups;
  std::map<int, size_t> group_index;  // group id → index in groups
  std::vector<PendingParameter> parameters;
  const size_t end = std::min(span.end, bytes.size());
  size_t pos = span.begin;
  bool past_declared_warned = false;
  while (pos + 2 <= end) {
    const std::string where = At(source, pos);
    const int8_t name_length = static_cast<int8_t>(bytes[pos]);
    const int8_t id = static_cast<int8_t>(bytes[pos + 1]);
    if (name_length == 0) break;  // the regular end of the records
    const size_t n = static_cast<size_t>(std::abs(static_cast<int>(name_length)));
    if (pos + 4 + n > end) {
      warnings->push_back(where + "a record runs past the end of the parameter section; stopped");
      break;
    }
    const auto name_bytes = bytes.subspan(pos + 2, n);
    if (id == 0 || !PrintableName(name_bytes)) {
      warnings->push_back(where + "a record with group id " + std::to_string(id) +
                          " and an unprintable name; the rest of the section is ignored");
      break;
    }
    const std::string name(name_bytes.begin(), name_bytes.end());
    const size_t offset_pos = pos + 2 + n;
    const int offset = codec.I16(&bytes[offset_pos]);
    if (offset < 0) {
      warnings->push_back(where + "record " + name + " points back (offset " + std::to_string(offset) +
                          "); the rest of the section is ignored");
      break;
    }
    bool last = offset == 0;
    size_t record_end = last ? end : offset_pos + static_cast<size_t>(offset);
    if (!last && !PlausibleRecordStart(bytes, record_end, end)) {
      // The offset leads nowhere: try the record's own length, then the offset byte-swapped
      // (c3d.org sample02 sgi_*.c3d stores one offset little-endian).
      const auto natural = NaturalRecordEnd(bytes, offset_pos + 2, id < 0, end);
      const size_t swapped = offset_pos + ((static_cast<uint16_t>(offset) >> 8) | ((offset & 0xff) << 8));
      std::string fix;
      if (natural && PlausibleRecordStart(bytes, *natural, end)) {
        record_end = *natural;
        fix = "the record's own length is used";
      } else if (PlausibleRecordStart(bytes, swapped, end)) {
        record_end = swapped;
        fix = "the byte-swapped offset is used";
      } else {
        record_end = std::min(record_end, end);
        last = true;
        fix = "the rest of the section is ignored";
      }
      warnings->push_back(where + "record " + name + ": offset " + std::to_string(offset) +
                          " leads to byte " + std::to_string(offset_pos + offset) +
                          ", where no record starts; " + fix);
    }
    if (record_end > span.declared_end && !past_declared_warned) {
      warnings->push_back(where + "records continue past the " +
                          std::to_string((span.declared_end - span.begin + 4) / 512) +
                          " blocks the section header declares");
      past_declared_warned = true;
    }
    const size_t q = offset_pos + 2;
    if (id < 0) {
      C3dGroup group;
      group.name = name;
      group.locked = name_length < 0;
      if (q < record_end) {
        size_t desc_length = bytes[q];
        desc_length = std::min(desc_length, record_end - (q + 1));
        group.description.assign(reinterpret_cast<const char*>(&bytes[q + 1]), desc_length);
      }
      if (group_index.count(-id)) {
        warnings->push_back(where + "group " + name + " repeats group id " + std::to_string(-id) +
                            "; ignored");
      } else {
        group_index[-id] = groups.size();
        groups.push_back(std::move(group));
      }
    } else {
      C3dParameter parameter;
      parameter.name = name;
      parameter.locked = name_length < 0;
      if (ParseParameterBody(bytes, q, record_end, codec, where, name, &parameter, warnings))
        parameters.push_back({id, std::move(parameter)});
    }
    if (last || record_end >= end) break;
    pos = record_end;
  }
  std::string duplicates;
  for (auto& pending : parameters) {
    auto it = group_index.find(pending.group_id);
    if (it == group_index.end()) {
      warnings->push_back(source + ": parameter " + pending.parameter.name + " belongs to group id " +
                          std::to_string(pending.group_id) + ", which has no group record; kept in " +
                          "group GROUP" + std::to_string(pending.group_id));
      C3dGroup group;
      group.name = "GROUP" + std::to_string(pending.group_id);
      it = group_index.emplace(pending.group_id, groups.size()).first;
      groups.push_back(std::move(group));
    }
    C3dGroup& group = groups[it->second];
    if (group.Find(pending.parameter.name)) {
      duplicates += (duplicates.empty() ? "" : ", ") + group.name + ":" + pending.parameter.name;
      continue;
    }
    group.parameters.push_back(std::move(pending.parameter));
  }
  if (!duplicates.empty())
    warnings->push_back(source + ": parameters that appear twice (the first of each is kept): " + duplicates);
  return groups;
}

Result<std::vector<uint8_t>> SerializeParameterRecords(const std::vector<C3dGroup>& groups,
                                                       const C3dCodec& codec) {
  if (groups.size() > 127) return InvalidArgument("C3D allows at most 127 groups, not " +
                                                  std::to_string(groups.size()));
  std::vector<uint8_t> out;
  size_t last_offset_pos = 0;
  bool any = false;
  auto put_name = [&](const std::string& name, bool locked, int id) -> Status {
    if (name.empty() || name.size() > 127)
      return InvalidArgument("C3D parameter or group name '" + name + "' must have 1 to 127 characters");
    const int length = static_cast<int>(name.size());
    out.push_back(static_cast<uint8_t>(static_cast<int8_t>(locked ? -length : length)));
    out.push_back(static_cast<uint8_t>(static_cast<int8_t>(id)));
    out.insert(out.end(), name.begin(), name.end());
    last_offset_pos = out.size();
    out.resize(out.size() + 2);
    any = true;
    return Status::Ok();
  };
  auto put_description = [&](const std::string& description, const std::string& owner) -> Status {
    if (description.size() > 255)
      return InvalidArgument("description of C3D " + owner + " is longer than 255 characters");
    out.push_back(static_cast<uint8_t>(description.size()));
    out.insert(out.end(), description.begin(), description.end());
    return Status::Ok();
  };
  auto close_record = [&](const std::string& owner) -> Status {
    const size_t offset = out.size() - last_offset_pos;
    if (offset > 32767)
      return InvalidArgument("C3D record " + owner + " is " + std::to_string(offset) +
                             " bytes; a record holds at most 32767");
    codec.PutU16(&out[last_offset_pos], static_cast<uint16_t>(offset));
    return Status::Ok();
  };
  for (size_t g = 0; g < groups.size(); ++g) {
    const C3dGroup& group = groups[g];
    const int id = static_cast<int>(g) + 1;
    if (Status s = put_name(group.name, group.locked, -id); !s.ok()) return s;
    if (Status s = put_description(group.description, group.name); !s.ok()) return s;
    if (Status s = close_record(group.name); !s.ok()) return s;
    for (const C3dParameter& p : group.parameters) {
      const std::string owner = group.name + ":" + p.name;
      if (p.dimensions.size() > 7) return InvalidArgument(owner + " has more than 7 dimensions");
      for (int d : p.dimensions)
        if (d < 0 || d > 255)
          return InvalidArgument(owner + " has dimension " + std::to_string(d) + " (C3D allows 0-255)");
      if (p.data.size() != p.ElementCount() * TypeSize(p.type))
        return InvalidArgument(owner + " holds " + std::to_string(p.data.size()) +
                               " bytes, its type and dimensions call for " +
                               std::to_string(p.ElementCount() * TypeSize(p.type)));
      if (Status s = put_name(p.name, p.locked, id); !s.ok()) return s;
      out.push_back(static_cast<uint8_t>(static_cast<int8_t>(p.type)));
      out.push_back(static_cast<uint8_t>(p.dimensions.size()));
      for (int d : p.dimensions) out.push_back(static_cast<uint8_t>(d));
      const size_t at = out.size();
      out.resize(at + p.data.size());
      FromCanonical(p.data, p.type, codec, out.data() + at);
      if (Status s = put_description(p.description, owner); !s.ok()) return s;
      if (Status s = close_record(owner); !s.ok()) return s;
    }
  }
  if (any) codec.PutU16(&out[last_offset_pos], 0);  // the last record
  return out;
}

}  // namespace internal

using internal::C3dCodec;
using internal::CanonicalCodec;
using internal::EqualsIgnoreCase;

size_t C3dParameter::ElementCount() const {
  size_t count = 1;
  for (int d : dimensions) count *= static_cast<size_t>(std::max(d, 0));
  return count;
}

std::vector<double> C3dParameter::Numbers() const {
  std::vector<double> values;
  const C3dCodec& codec = CanonicalCodec();
  switch (type) {
    case C3dType::kChar:
    case C3dType::kByte:
      for (uint8_t b : data) values.push_back(static_cast<int8_t>(b));
      break;
    case C3dType::kInt16:
      for (size_t i = 0; i + 2 <= data.size(); i += 2) values.push_back(codec.I16(&data[i]));
      break;
    case C3dType::kFloat:
      for (size_t i = 0; i + 4 <= data.size(); i += 4) values.push_back(codec.F32(&data[i]));
      break;
  }
  return values;
}

std::vector<uint32_t> C3dParameter::Unsigned16s() const {
  std::vector<uint32_t> values;
  if (type == C3dType::kInt16) {
    for (size_t i = 0; i + 2 <= data.size(); i += 2) values.push_back(CanonicalCodec().U16(&data[i]));
  } else {
    for (double v : Numbers()) values.push_back(v > 0 && v < 4.3e9 ? static_cast<uint32_t>(v) : 0u);
  }
  return values;
}

std::vector<std::string> C3dParameter::Strings() const {
  std::vector<std::string> strings;
  if (type != C3dType::kChar) return strings;
  const char* chars = reinterpret_cast<const char*>(data.data());
  if (dimensions.size() <= 1) {
    strings.push_back(internal::TrimC3dString(std::string_view(chars, data.size())));
    return strings;
  }
  const size_t width = static_cast<size_t>(std::max(dimensions[0], 0));
  const size_t count = width == 0 ? data.size() : data.size() / width;
  if (width == 0) {
    // Zero-length strings (PhoeniX Dance.c3d): as many empty strings as the other dimensions say.
    size_t n = 1;
    for (size_t d = 1; d < dimensions.size(); ++d) n *= static_cast<size_t>(std::max(dimensions[d], 0));
    strings.assign(n, "");
    return strings;
  }
  for (size_t i = 0; i < count; ++i)
    strings.push_back(internal::TrimC3dString(std::string_view(chars + i * width, width)));
  return strings;
}

C3dParameter MakeInt16Parameter(std::string name, const std::vector<int>& values,
                                std::vector<int> dimensions) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kInt16;
  p.dimensions = dimensions.empty() && values.size() != 1 ? std::vector<int>{static_cast<int>(values.size())}
                                                          : std::move(dimensions);
  p.data.resize(values.size() * 2);
  for (size_t i = 0; i < values.size(); ++i)
    CanonicalCodec().PutU16(&p.data[2 * i], static_cast<uint16_t>(values[i]));
  return p;
}

C3dParameter MakeFloatParameter(std::string name, const std::vector<double>& values,
                                std::vector<int> dimensions) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kFloat;
  p.dimensions = dimensions.empty() && values.size() != 1 ? std::vector<int>{static_cast<int>(values.size())}
                                                          : std::move(dimensions);
  p.data.resize(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i)
    CanonicalCodec().PutF32(&p.data[4 * i], static_cast<float>(values[i]));
  return p;
}

C3dParameter MakeStringsParameter(std::string name, const std::vector<std::string>& values,
                                  int min_width) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kChar;
  size_t width = static_cast<size_t>(std::max(min_width, 1));
  for (const auto& v : values) width = std::max(width, v.size());
  p.dimensions = {static_cast<int>(width), static_cast<int>(values.size())};
  p.data.assign(width * values.size(), ' ');
  for (size_t i = 0; i < values.size(); ++i)
    std::copy(values[i].begin(), values[i].end(), p.data.begin() + i * width);
  return p;
}

C3dParameter MakeStringParameter(std::string name, const std::string& value) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kChar;
  p.dimensions = {static_cast<int>(value.size())};
  p.data.assign(value.begin(), value.end());
  return p;
}

const C3dParameter* C3dGroup::Find(std::string_view parameter) const {
  for (const auto& p : parameters)
    if (EqualsIgnoreCase(p.name, parameter)) return &p;
  return nullptr;
}

C3dParameter* C3dGroup::Find(std::string_view parameter) {
  for (auto& p : parameters)
    if (EqualsIgnoreCase(p.name, parameter)) return &p;
  return nullptr;
}

void C3dGroup::Set(C3dParameter parameter) {
  if (C3dParameter* existing = Find(parameter.name)) {
    if (parameter.description.empty()) parameter.description = existing->description;
    parameter.locked = parameter.locked || existing->locked;
    parameter.name = existing->name;
    *existing = std::move(parameter);
    return;
  }
  parameters.push_back(std::move(parameter));
}

void C3dGroup::Erase(std::string_view parameter) {
  std::erase_if(parameters, [&](const C3dParameter& p) { return EqualsIgnoreCase(p.name, parameter); });
}

}  // namespace mocap::formats
