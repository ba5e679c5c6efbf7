// The suites tests' guard against silent MuJoCo complaints, as MuJoCo's own test fixture has: a
// test during which MuJoCo reported an error or a warning through the trap fails (the test
// program exits 1 naming it, which fails it under ctest), unless the test says it expects them.
#pragma once

namespace eh::suites::testing {

/// Marks the running test as one that provokes MuJoCo errors or warnings on purpose.
void ExpectMujocoMessagesInThisTest();

}  // namespace eh::suites::testing
