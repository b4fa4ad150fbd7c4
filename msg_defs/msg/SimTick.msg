# Published by the simulator (or a lockstep-capable driver) after all sensor messages of a
# control tick. Lets subscribers assemble one tick's data even though DDS orders messages only
# per topic: tick k is complete once message_counts[i] messages of topics[i] stamped within
# (epoch_start + sim_time_s - period_s, epoch_start + sim_time_s] have arrived.
#
# Epochs (docs/design.md, "Epochs and ticks"): every scene load or reset starts a new epoch;
# its ticks count from 0 and its sim_time_s from 0 again, while header stamps (ROS time, and
# /clock) keep running: stamp = epoch_start + sim_time_s, epoch_start a whole second past the
# end of the previous epoch. So (epoch, tick) names a tick for the whole life of the graph and
# no stamp of an old epoch falls into a tick window of a new one.
std_msgs/Header header
uint64 tick
float64 sim_time_s          # time inside the epoch (0 at the scene's start)
float64 period_s
bool lockstep               # true: the simulator waits for ControlCommand(epoch, tick) to go on
string[] topics
uint32[] message_counts
uint32 epoch                # scene epoch: 0 at start-up, +1 per /sim/load_scene or /sim/reset
builtin_interfaces/Time epoch_start  # ROS time of sim_time_s = 0 in this epoch (whole seconds)
string hand                 # the scene's hand: nodes interpreting the sensors follow it
