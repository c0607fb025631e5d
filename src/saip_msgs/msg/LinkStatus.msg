# State of the simulated FRI link (the KUKA Fast Research Interface stand-in).
# Statistics are over the last quality_window cycles (FRI: the last 100 packets).

std_msgs/Header header

# FRI modes, numbered as FRI_STATE_MON / FRI_STATE_CMD in friComm.h:
# MONITOR = data only, commands ignored, arm on its brakes; COMMAND = commands applied.
uint8 MODE_MONITOR=1
uint8 MODE_COMMAND=2
uint8 mode

# FRI quality, as in friComm.h.
uint8 QUALITY_UNACCEPTABLE=0
uint8 QUALITY_BAD=1
uint8 QUALITY_OK=2
uint8 QUALITY_PERFECT=3
uint8 quality

# True while the arm is held in the safe state (drives off, brakes closed).
bool braking
# Why the link is in MONITOR mode: none, startup, command_timeout, quality, velocity_limit,
# position_limit; and the last fault's message.
string reason
string last_fault

# Counters since start (cycles).
uint64 cycles
uint64 answered
uint32 consecutive_misses
uint64 total_misses
uint64 bridged             # missed cycles bridged by holding the previous command
uint64 late                # commands that arrived after their cycle closed
uint64 duplicates
uint64 unknown_stamps      # commands answering no state this link sent
uint64 rejected            # non-finite, wrong length or unknown joint names
uint64 saturated           # commands clipped at the axis effort limits
uint64 faults              # times the link dropped to MONITOR mode

float64 answer_rate        # share of cycles answered in time [0..1]
float64 miss_rate          # share of cycles missed [0..1]
# Command latency: state published -> its command received [s], over the quality window:
# the mean (and the jitter) of the answers that came in time, as the quality judges them;
# p50, p99 and max of every answer, late ones included.
float64 latency_mean
float64 latency_p50
float64 latency_p99
float64 latency_max
# Standard deviation of the in-time answers' latency [s].
float64 jitter
