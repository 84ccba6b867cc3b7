# A motor variant 40 % heavier than the file's (0.170 kg -> 0.238 kg): stages 0..1 weigh
# 68 g more, with their CoG drawn towards the motor; stages 2..3 (motor removed) as stated.
format_version: 1
name: screwdriver_heavy_motor
product: screwdriver
description: the motor is 40 % heavier than stated
components:
  motor: {mass_scale: 1.4}
