# Every stage is 40 % heavier than its file says and its CoG 20 mm towards -y: a battery pack left
# in the housing that no removal takes out.
format_version: 1
name: screwdriver_battery_left_in
product: screwdriver
description: every stage +40 % mass, CoG 20 mm towards -y
stages:
  0: {mass_scale: 1.4, cog_offset_m: [0.0, -0.020, 0.0]}
  1: {mass_scale: 1.4, cog_offset_m: [0.0, -0.020, 0.0]}
  2: {mass_scale: 1.4, cog_offset_m: [0.0, -0.020, 0.0]}
  3: {mass_scale: 1.4, cog_offset_m: [0.0, -0.020, 0.0]}
