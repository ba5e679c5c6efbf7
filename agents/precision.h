// The arithmetic precision of a learner's convolutions, and whether this machine runs it
// natively. Torch-free: the registry refuses a precision the host cannot run at planning, before
// the learners' module is loaded.
#pragma once

#include <string>
#include <string_view>

#include "common/enum_names.h"

namespace eh::agents {

/// Which precision a learner's convolutions and transposed convolutions (and the continuous
/// learners' linear projection of the conv features to the latent) compute in. LayerNorms,
/// heads, losses, targets, optimiser state and replay stay fp32 in both.
enum class Precision {
  kFp32,  ///< every tensor fp32 (the default)
  kBf16,  ///< those layers under bfloat16 autocast, their outputs cast back to fp32
};

/// The setting's values as `--agent-config '{"precision": ...}'` spells them.
inline constexpr auto kPrecisionNames =
    MakeEnumNames<Precision>("precision", {{Precision::kFp32, "fp32"}, {Precision::kBf16, "bf16"}});

/// Whether a /proc/cpuinfo text lists an instruction set that computes bfloat16 natively
/// (x86's avx512_bf16 or amx_bf16; Arm's bf16), the flags oneDNN's bf16 kernels dispatch on.
bool CpuInfoHasBf16(std::string_view cpuinfo);

/// Why `precision` cannot run natively on this host's CPU ("" when it can): bf16 without the
/// instructions would fall back to emulation several times slower than fp32, so it is refused
/// rather than run silently slow.
std::string PrecisionUnsupportedBecause(Precision precision);

}  // namespace eh::agents
