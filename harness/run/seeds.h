// Seed derivation: every random stream of a run comes from the run seed by a fixed rule.
#pragma once

#include <cstdint>

namespace eh::harness {

/// Which stream a derived seed is for.
enum class SeedStream : uint64_t {
  kTrainEnv = 1,
  kTrainAgent = 2,
  kEvalEnv = 3,
  kEvalAgent = 4,
  kAgentInit = 5
};

/// SplitMix64 mix of (run seed, stream, index): distinct, reproducible, well spread.
uint64_t DeriveSeed(uint64_t run_seed, SeedStream stream, uint64_t index);

}  // namespace eh::harness
