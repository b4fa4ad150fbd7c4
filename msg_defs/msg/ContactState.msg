# Per-link contact state of the whole hand, published by contact_detector.
uint8 ERROR_NONE=0
uint8 ERROR_AMBIGUOUS=1     # §2.3 truth table: indeterminate contact over a large region
uint8 ERROR_SENSOR_STALE=2  # an input stream went silent; contact state is not trustworthy

std_msgs/Header header
uint64 tick                 # lockstep tick of the sensor data this state was computed from
uint32 epoch                # SimTick.epoch of that tick ((epoch, tick) names it)
LinkContact[] links
uint8 error_state
string error_detail
string[] stale_inputs       # names of sensor topics that went silent

# The §2.3 truth-table verdict closed in this update ("" when none closed)
string verdict_kind         # "", "none", "sharp" or "ambiguous"
string verdict_link         # link of a sharp contact
string[] verdict_pads       # piezo pads that fired in the window
string verdict_rule         # which table row matched
float64 verdict_t_first     # s, first pad onset of the window
