# fixture_msgs/msg/TrialMarker: bounds one active interval of one trial
std_msgs/Header header
string object       # product name, e.g. "screwdriver"
string kind         # "operation" or "directional"
string name         # removal, tightening, dis-1, dis-2, dis-3, or x-p, x-n, y-p, y-n, z-p, a-p, a-n, b-p, b-n, c-p, c-n
uint32 trial        # 0-based trial index within (object, name)
bool active         # true where the active interval starts, false where it ends
uint8 stage         # disassembly stage the trial belongs to (0 = intact); appended last so bags
                    # written before it existed still decode (their markers read as stage 0)
