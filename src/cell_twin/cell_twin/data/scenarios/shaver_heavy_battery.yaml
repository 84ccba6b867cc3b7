# The shaver's battery weighs 20 g more than stated (0.032 kg -> 0.052 kg), and the body's CoG
# lies 8 mm further +x at the last stage.
format_version: 1
name: shaver_heavy_battery
product: shaver
description: battery +20 g; CoG 8 mm +x at the last stage
components:
  battery: {mass_offset_kg: 0.020}
stages:
  3: {cog_offset_m: [0.008, 0.0, 0.0]}
