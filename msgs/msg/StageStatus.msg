# fixture_msgs/msg/StageStatus: progress of the stage the sequencer runs. Published on
# /cell/stage_status (reliable, transient-local) as the answer to every StageRequest (accepted or
# rejected, carrying the request's stamp), at every trial boundary and at the end.
string STATE_IDLE=idle
string STATE_ACCEPTED=accepted  # the request was taken; `running` follows
string STATE_REJECTED=rejected  # the request was refused; `message` says why
string STATE_RUNNING=running
string STATE_DONE=done
string STATE_FAILED=failed

std_msgs/Header header
string object                   # product name
uint32 stage                    # 0-based stage index
string state                    # one of STATE_*
uint32 trials_done              # trials finished in this stage
uint32 trials_total             # trials planned in this stage
uint32 trials_failed            # trials whose operation reported failure
string message                  # what is happening / why it failed
builtin_interfaces/Time request_stamp   # header.stamp of the StageRequest this status answers
