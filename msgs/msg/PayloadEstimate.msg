# fixture_msgs/msg/PayloadEstimate: what the F/T sensor under the fixture weighed at the start of
# a stage (product held, tool away, stationary window), against the product file. Published by the
# sequencer on /cell/payload_estimate (reliable, transient-local, one per stage kept) and recorded.
# Mass from the static F_z above the empty-fixture baseline; CoG x, y from M_x, M_y over it, carried
# from the sensor frame into the object frame (the product file's frame) by the cell geometry.
# Sigmas are standard errors of the window's mean (sensor noise), not calibration errors.
std_msgs/Header header          # stamp: end of the wrench window; frame_id: "object"
string object                   # product name
uint8 stage                     # 0-based stage whose product was weighed
bool accepted                   # false: refused; `reason` names why and the numbers may be NaN
string reason                   # "" when accepted, else "<code>: <detail>" (codes: no_baseline,
                                # too_few_samples, not_stationary, tool_active, tool_contact,
                                # no_load)
float64 mass_kg                 # identified mass [kg]
float64 mass_sigma_kg           # its standard error [kg]
geometry_msgs/Point cog_m       # identified CoG, object frame [m]; z is the file's (not observable)
geometry_msgs/Vector3 cog_sigma_m   # standard errors of x, y [m]; z NaN (not measured)
uint32 sample_count             # wrench samples in the window
float64 file_mass_kg            # the product file's mass of this stage [kg]
geometry_msgs/Point file_cog_m  # the product file's CoG of this stage, object frame [m]
float64 removed_mass_kg         # previous stage's identified mass minus this one's: the component
                                # removed in between [kg]; NaN at stage 0 or without both estimates
float64 removed_mass_sigma_kg   # its standard error [kg]
builtin_interfaces/Time window_start   # first and last sample of the wrench window (sample stamps)
builtin_interfaces/Time window_end
