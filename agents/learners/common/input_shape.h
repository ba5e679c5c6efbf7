// The sizes of what a learner's networks read, shared by the sac and der families' shape structs.
#pragma once

namespace eh::agents {

/// A learner's input sizes: pixels [channels, height, width] (after augmentation) or state.
struct InputShape {
  bool pixels = true;
  int channels = 9;
  int height = 84;
  int width = 84;
  int state_dim = 0;
};

}  // namespace eh::agents
