#include "agents/common/augment.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace eh::agents {
namespace {

using categories::Augmentation;

size_t PlaneBytes(const ImageShape& s) {
  return static_cast<size_t>(s.h) * static_cast<size_t>(s.w);
}

size_t SampleBytes(const ImageShape& s) { return static_cast<size_t>(s.c) * PlaneBytes(s); }

// Copies the oh × ow window at (oy, ox) of every channel of one sample. Coordinates outside the
// image take the nearest edge pixel, which is replicate padding without materialising the pad.
void CropSample(const uint8_t* in, const ImageShape& s, int oy, int ox, int oh, int ow,
                uint8_t* out) {
  for (int c = 0; c < s.c; ++c) {
    const uint8_t* plane = in + static_cast<size_t>(c) * PlaneBytes(s);
    for (int y = 0; y < oh; ++y) {
      const int sy = std::clamp(oy + y, 0, s.h - 1);
      const uint8_t* row = plane + static_cast<size_t>(sy) * static_cast<size_t>(s.w);
      uint8_t* dst =
          out + (static_cast<size_t>(c) * static_cast<size_t>(oh) + static_cast<size_t>(y)) *
                    static_cast<size_t>(ow);
      if (ox >= 0 && ox + ow <= s.w) {
        std::memcpy(dst, row + ox, static_cast<size_t>(ow));
      } else {
        for (int x = 0; x < ow; ++x) dst[x] = row[std::clamp(ox + x, 0, s.w - 1)];
      }
    }
  }
}

void FlipSample(const uint8_t* in, const ImageShape& s, uint8_t* out) {
  for (int c = 0; c < s.c; ++c) {
    for (int y = 0; y < s.h; ++y) {
      const size_t row =
          (static_cast<size_t>(c) * static_cast<size_t>(s.h) + static_cast<size_t>(y)) *
          static_cast<size_t>(s.w);
      std::reverse_copy(in + row, in + row + static_cast<size_t>(s.w), out + row);
    }
  }
}

// A quarter turn k times (1..3) counter-clockwise, as torch.rot90(k, dims=[2, 3]) turns a square
// image: out(y, x) = in(x, w-1-y) for k = 1, in(h-1-y, w-1-x) for 2, in(w-1-x, y) for 3. Pixels
// are moved, never interpolated.
void RotateSample90(const uint8_t* in, const ImageShape& s, int k, uint8_t* out) {
  const size_t w = static_cast<size_t>(s.w);
  const int n = s.w;  // square: h == w (Validate)
  for (int c = 0; c < s.c; ++c) {
    const uint8_t* p = in + static_cast<size_t>(c) * PlaneBytes(s);
    uint8_t* q = out + static_cast<size_t>(c) * PlaneBytes(s);
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        int sy = y, sx = x;
        if (k == 1) {
          sy = x;
          sx = n - 1 - y;
        } else if (k == 2) {
          sy = n - 1 - y;
          sx = n - 1 - x;
        } else {
          sy = n - 1 - x;
          sx = y;
        }
        q[static_cast<size_t>(y) * w + static_cast<size_t>(x)] =
            p[static_cast<size_t>(sy) * w + static_cast<size_t>(sx)];
      }
    }
  }
}

// DrQ's intensity factor, applied in place to one sample (rounded, saturated at 255).
void ScaleSample(uint8_t* data, size_t bytes, double factor) {
  for (size_t i = 0; i < bytes; ++i) {
    const double v = std::round(data[i] * factor);
    data[i] = static_cast<uint8_t>(std::min(v, 255.0));
  }
}

double IntensityFactor(const AugmentSpec& spec, std::mt19937_64* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return 1.0 + spec.intensity_scale * std::clamp(normal(*rng), -2.0, 2.0);
}

}  // namespace

Status Augmenter::Validate(const ImageShape& in) const {
  if (in.n < 0 || in.c < 1 || in.h < 1 || in.w < 1) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("augment: bad image shape {}x{}x{}x{}", in.n, in.c, in.h, in.w));
  }
  if (spec_.kind == Augmentation::kCrop &&
      (spec_.crop_size < 1 || spec_.crop_size > in.h || spec_.crop_size > in.w)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("augment: crop to {} needs images of at least that size, got {}x{}",
                            spec_.crop_size, in.h, in.w));
  }
  if (spec_.kind == Augmentation::kRotate && in.h != in.w) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("augment: rotate turns by quarter turns and needs square images, got "
                            "{}x{}",
                            in.h, in.w));
  }
  if (spec_.shift_pad < 0 || spec_.intensity_scale < 0 ||
      !(spec_.rotate_probability >= 0 && spec_.rotate_probability <= 1) ||
      !(spec_.flip_probability >= 0 && spec_.flip_probability <= 1)) {
    return Fail(ErrorCode::kInvalidArgument, "augment: an augmentation parameter is out of range");
  }
  return {};
}

ImageShape Augmenter::OutputShape(const ImageShape& in) const {
  ImageShape out = in;
  if (spec_.kind == Augmentation::kCrop) out.h = out.w = spec_.crop_size;
  return out;
}

void Augmenter::Train(const uint8_t* in, const ImageShape& s, uint8_t* out,
                      std::mt19937_64* rng) const {
  const ImageShape os = OutputShape(s);
  const size_t ib = SampleBytes(s);
  const size_t ob = SampleBytes(os);
  for (int i = 0; i < s.n; ++i) {
    const uint8_t* src = in + static_cast<size_t>(i) * ib;
    uint8_t* dst = out + static_cast<size_t>(i) * ob;
    switch (spec_.kind) {
      case Augmentation::kNone:
        std::memcpy(dst, src, ib);
        break;
      case Augmentation::kCrop: {
        std::uniform_int_distribution<int> oy(0, s.h - os.h);
        std::uniform_int_distribution<int> ox(0, s.w - os.w);
        const int y = oy(*rng);
        CropSample(src, s, y, ox(*rng), os.h, os.w, dst);
        break;
      }
      case Augmentation::kFlip:
        if (std::bernoulli_distribution(spec_.flip_probability)(*rng)) {
          FlipSample(src, s, dst);
        } else {
          std::memcpy(dst, src, ib);
        }
        break;
      case Augmentation::kRotate: {
        // RAD draws both numbers for every sample: whether to turn, and by how many quarters.
        const bool turn = std::bernoulli_distribution(spec_.rotate_probability)(*rng);
        const int quarters = std::uniform_int_distribution<int>(1, 3)(*rng);
        if (turn) {
          RotateSample90(src, s, quarters, dst);
        } else {
          std::memcpy(dst, src, ib);
        }
        break;
      }
      case Augmentation::kShift:
      case Augmentation::kShiftIntensity: {
        // Pad by p on every side then crop back to h × w: offsets uniform in [-p, p].
        std::uniform_int_distribution<int> off(-spec_.shift_pad, spec_.shift_pad);
        const int y = off(*rng);
        CropSample(src, s, y, off(*rng), s.h, s.w, dst);
        if (spec_.kind == Augmentation::kShiftIntensity) {
          ScaleSample(dst, ib, IntensityFactor(spec_, rng));
        }
        break;
      }
      case Augmentation::kIntensity:
        std::memcpy(dst, src, ib);
        ScaleSample(dst, ib, IntensityFactor(spec_, rng));
        break;
    }
  }
}

void Augmenter::Eval(const uint8_t* in, const ImageShape& s, uint8_t* out) const {
  if (spec_.kind != Augmentation::kCrop) {
    std::memcpy(out, in, s.bytes());
    return;
  }
  const ImageShape os = OutputShape(s);
  for (int i = 0; i < s.n; ++i) {
    CropSample(in + static_cast<size_t>(i) * SampleBytes(s), s, (s.h - os.h) / 2, (s.w - os.w) / 2,
               os.h, os.w, out + static_cast<size_t>(i) * SampleBytes(os));
  }
}

nlohmann::json Augmenter::ToJson() const {
  nlohmann::json j = {{"kind", categories::ToString(spec_.kind)}};
  switch (spec_.kind) {
    case Augmentation::kCrop:
      j["crop_size"] = spec_.crop_size;
      j["eval"] = "centre crop";
      break;
    case Augmentation::kFlip:
      j["probability"] = spec_.flip_probability;
      break;
    case Augmentation::kRotate:
      j["probability"] = spec_.rotate_probability;
      j["quarter_turns"] = "1, 2 or 3 counter-clockwise (torch.rot90 over h, w), equally likely";
      break;
    case Augmentation::kShift:
      j["pad"] = spec_.shift_pad;
      j["padding"] = "replicate";
      break;
    case Augmentation::kShiftIntensity:
      j["pad"] = spec_.shift_pad;
      j["padding"] = "replicate";
      j["intensity_scale"] = spec_.intensity_scale;
      break;
    case Augmentation::kIntensity:
      j["intensity_scale"] = spec_.intensity_scale;
      break;
    case Augmentation::kNone:
      break;
  }
  j["applies_to"] = "sampled training batches; one transform per sample, all channels alike";
  return j;
}

}  // namespace eh::agents
