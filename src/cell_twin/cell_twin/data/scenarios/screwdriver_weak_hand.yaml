# Hand 2's balloon leaks: its seal holds 30 % of the model's F_suc and T_suc.
format_version: 1
name: screwdriver_weak_hand
product: screwdriver
description: hand 2 seals at 30 % of its model's suction force and torque
hands:
  2: {force_factor: 0.3, torque_factor: 0.3}
