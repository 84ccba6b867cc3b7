# fixture_msgs/msg/FixtureState: all balloon hands at one instant.
std_msgs/Header header
HandState[] hands               # ordered by hand_id
bool armed                      # fixture/arm set (or require_arming false): motion and venting allowed
bool layout_applied             # the last ApplyLayout is still valid (no module rebooted or re-homed since); grip is refused while false
