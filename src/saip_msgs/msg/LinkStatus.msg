# State of the simulated FRI link (the KUKA Fast Research Interface stand-in), once a cycle.

std_msgs/Header header

# FRI modes: MONITOR = data only, commands ignored; COMMAND = commands applied.
uint8 MODE_MONITOR=0
uint8 MODE_COMMAND=1
uint8 mode

# FRI quality over the last 100 cycles.
uint8 QUALITY_UNACCEPTABLE=0
uint8 QUALITY_BAD=1
uint8 QUALITY_OK=2
uint8 QUALITY_PERFECT=3
uint8 quality

# True while the arm is held in the safe state (brakes), e.g. after too many missed commands.
bool braking
# Why the link last left COMMAND mode (empty while in COMMAND mode since start).
string reason

# Cycles in a row without a fresh command, and totals since start.
uint32 consecutive_misses
uint64 total_misses
uint64 total_cycles
# Commands refused (non-finite, wrong length or names).
uint64 rejected_commands

# Share of the last 100 cycles answered in time [0..1].
float64 answer_rate
# Command latency (state published -> its command received) over the last 100 cycles [s].
float64 latency_p50
float64 latency_p99
float64 latency_max
# Standard deviation of the cycle period over the last 100 cycles [s].
float64 jitter
