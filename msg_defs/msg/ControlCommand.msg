# One control tick's commands. In lockstep pacing the simulator advances tick k only after the
# ControlCommand with tick == k of the current epoch arrives (the controller answers every
# sensor tick). A command of an older epoch is stale and ignored (SimTick.epoch).
std_msgs/Header header
uint64 tick
uint32 epoch                # SimTick.epoch of the tick answered
ArmCommand arm
HandCommand hand
