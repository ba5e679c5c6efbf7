#include "suites/dmc/randomise.h"

namespace eh::suites::dmc {

void RandomiseLimitedAndRotationalJoints(const mjModel& m, mjData* d, std::mt19937_64* rng) {
  constexpr double kPi = 3.14159265358979323846;
  for (int j = 0; j < m.njnt; ++j) {
    const bool hinge = m.jnt_type[j] == mjJNT_HINGE;
    if (!m.jnt_limited[j] && !hinge) continue;
    const double lo = m.jnt_limited[j] ? m.jnt_range[2 * j] : -kPi;
    const double hi = m.jnt_limited[j] ? m.jnt_range[2 * j + 1] : kPi;
    d->qpos[m.jnt_qposadr[j]] = std::uniform_real_distribution<double>(lo, hi)(*rng);
  }
}

}  // namespace eh::suites::dmc
