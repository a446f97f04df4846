// Byte order and float format of the three C3D processors, for the reader and the writer.
//
// Intel: little-endian int16, IEEE float. DEC: little-endian int16, VAX F-float (value
// 0.1f × 2^(e−128), the two 16-bit words swapped against IEEE's). MIPS/SGI: big-endian both.
// Conversions between VAX F and IEEE are exact for every normal value; VAX exponent 0 reads as 0.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "services/formats/c3d.h"

namespace mocap::formats::internal {

inline uint16_t LoadLe16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
inline uint16_t LoadBe16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }
inline uint32_t LoadLe32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
inline uint32_t LoadBe32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
inline void StoreLe16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void StoreBe16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v >> 8);
  p[1] = static_cast<uint8_t>(v);
}
inline void StoreLe32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline void StoreBe32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * (3 - i)));
}

// VAX F-float bits (sign, 8-bit exponent biased 128, 23-bit fraction of 0.1f) to IEEE.
inline float VaxToIeee(uint32_t vax) {
  const uint32_t sign = vax & 0x80000000u;
  const uint32_t exponent = (vax >> 23) & 0xffu;
  const uint32_t fraction = vax & 0x7fffffu;
  if (exponent == 0) return 0.0f;  // zero (or the reserved operand, which has no value)
  if (exponent > 2) return std::bit_cast<float>(sign | ((exponent - 2) << 23) | fraction);
  // IEEE subnormal range: value = 1.f × 2^(exponent − 129).
  const float magnitude =
      std::ldexp(static_cast<float>(fraction | 0x800000u), static_cast<int>(exponent) - 129 - 23);
  return sign ? -magnitude : magnitude;
}

// IEEE to VAX F bits; values beyond VAX's range saturate, NaN and values below it give 0.
inline uint32_t IeeeToVax(float value) {
  if (!(value == value) || value == 0.0f) return 0;
  const uint32_t sign = std::signbit(value) ? 0x80000000u : 0u;
  int exp2 = 0;
  const float m = std::frexp(std::fabs(value), &exp2);  // value = m × 2^exp2, m in [0.5, 1)
  const int exponent = exp2 + 128;
  if (exponent < 1) return 0;
  if (exponent > 255 || std::isinf(value)) return sign | 0x7fffffffu;
  const uint32_t fraction = static_cast<uint32_t>(std::ldexp(m, 24)) & 0x7fffffu;
  return sign | (static_cast<uint32_t>(exponent) << 23) | fraction;
}

// Reads and writes the int16 and float32 words of one processor.
class C3dCodec {
 public:
  explicit C3dCodec(C3dProcessor processor) : processor_(processor) {}
  C3dProcessor processor() const { return processor_; }

  uint16_t U16(const uint8_t* p) const {
    return processor_ == C3dProcessor::kSgi ? LoadBe16(p) : LoadLe16(p);
  }
  int16_t I16(const uint8_t* p) const { return static_cast<int16_t>(U16(p)); }
  float F32(const uint8_t* p) const {
    switch (processor_) {
      case C3dProcessor::kIntel: return std::bit_cast<float>(LoadLe32(p));
      case C3dProcessor::kSgi: return std::bit_cast<float>(LoadBe32(p));
      case C3dProcessor::kDec: {
        // The file holds the VAX word as [b2 b3 b0 b1] of its little-endian IEEE-style layout.
        const uint32_t vax = static_cast<uint32_t>(LoadLe16(p)) << 16 | LoadLe16(p + 2);
        return VaxToIeee(vax);
      }
    }
    return 0.0f;
  }
  void PutU16(uint8_t* p, uint16_t v) const {
    if (processor_ == C3dProcessor::kSgi) StoreBe16(p, v);
    else StoreLe16(p, v);
  }
  void PutI16(uint8_t* p, int16_t v) const { PutU16(p, static_cast<uint16_t>(v)); }
  void PutF32(uint8_t* p, float v) const {
    switch (processor_) {
      case C3dProcessor::kIntel: StoreLe32(p, std::bit_cast<uint32_t>(v)); return;
      case C3dProcessor::kSgi: StoreBe32(p, std::bit_cast<uint32_t>(v)); return;
      case C3dProcessor::kDec: {
        const uint32_t vax = IeeeToVax(v);
        StoreLe16(p, static_cast<uint16_t>(vax >> 16));
        StoreLe16(p + 2, static_cast<uint16_t>(vax));
        return;
      }
    }
  }

 private:
  C3dProcessor processor_;
};

// The canonical encoding of C3dParameter::data (Intel).
inline const C3dCodec& CanonicalCodec() {
  static const C3dCodec codec(C3dProcessor::kIntel);
  return codec;
}

}  // namespace mocap::formats::internal
