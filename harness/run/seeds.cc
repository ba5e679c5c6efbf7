#include "harness/run/seeds.h"

namespace eh::harness {
namespace {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

uint64_t DeriveSeed(uint64_t run_seed, SeedStream stream, uint64_t index) {
  return SplitMix64(SplitMix64(SplitMix64(run_seed) ^ static_cast<uint64_t>(stream)) ^ index);
}

}  // namespace eh::harness
