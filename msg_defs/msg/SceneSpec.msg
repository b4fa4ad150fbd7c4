# A whole scene: hand, object, seed, arm. Empty fields take the defaults (the hand's arm
# profile and start pose, config/hands.yaml), not what the simulator was launched with.
string hand                 # "sdm", "ihy", "test_finger"; suffix "_stiff" for stiff fingers
ObjectSpec object
uint32 seed
string arm                  # arm profile of config/sim.yaml (wam | baxter | ideal); "" = the hand's
float64[] arm_start         # palm start pose [x, y, z, yaw] (m, rad); empty = the hand's default
