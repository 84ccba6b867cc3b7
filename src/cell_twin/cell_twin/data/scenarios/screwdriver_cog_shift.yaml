# The screwdriver's CoG lies 15 mm off what its file says (+x, -y), at every stage; mass as stated.
format_version: 1
name: screwdriver_cog_shift
product: screwdriver
description: CoG 15 mm off the file's (10 mm +x, 11 mm -y) at every stage
stages:
  0: {cog_offset_m: [0.010, -0.011, 0.0]}
  1: {cog_offset_m: [0.010, -0.011, 0.0]}
  2: {cog_offset_m: [0.010, -0.011, 0.0]}
  3: {cog_offset_m: [0.010, -0.011, 0.0]}
