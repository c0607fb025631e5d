# Fig. 6.2: periodic joint motion (A1, A2 sines) with feedforward, under E_max and P_max.
# E_max 1.5 J: with the drives' rotor inertia the reference motion itself carries up to
# 1.37 J of kinetic energy (0.47 J without). Under a lower E_max the thesis' feedforward
# (feedforward_energy_limited: false), which λ does not scale, drives T_K past E_max once
# the spring is off (λ = 0); the feedforward energy limiter μ keeps T_K below E_max at any
# E_max (REPORT.md: "what E_max while tracking costs", an offline sweep of this scenario).
name: fig6_02_periodic
description: Sines on A1 and A2 (0.5 Hz), sent as one joint trajectory with r, rd, rdd every 10 ms.
duration: 4.5
sim: {scene_file: ../scene.yaml}
controller: {e_max: 1.5, p_max: 1.0, feedforward_enabled: true}
references:
  - {kind: joint_sine, start: 0.5, stop: 4.5, frequency: 0.5, period: 0.01,
     center: [0.0, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0], amplitude: [0.4, 0.15, 0.0, 0.0, 0.0, 0.0, 0.0]}
