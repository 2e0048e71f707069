# re330_like.yaml without its stitch wires: the reference for what the stitch wire does
# (same wires, tensions, supports; the stitch droppers hang from the messenger instead).
# Figures from ../shared/docs/realistic-lines.md ("realistic lines" notes, §Config-ready
# figures); [src] read in the source the notes name, [unsure] a secondary source,
# [derived] arithmetic. Every other value is an
# assumption, most of them taken over from en50318.yaml, and says why.
# `cpvt elasticity --catenary re330_like --without-stitch` builds the same variant.
name: re330_like_unstitched
description: Re-330-like catenary without stitch wire (re330_like.yaml with its stitch droppers hung from the messenger), 10 spans of 60 m, 27 kN / 21 kN
spans:
  number: 10            # -; assumption: the EN 50318-style 10-span test layout, analysis on the central spans
  length_m: 60.0        # m; Re330 spans 36–65 m, 18 m stitch for 55–65 m spans (notes [unsure]); assumption: 60 m as in en50318.yaml
encumbrance_m: 1.8      # m; Re330 system height on open line (notes: DB project pages [src])
presag_mm: 0.0          # mm; assumption: laid without presag (the ADIF C-350 system, notes ["without presag" unsure])
contact_wire:
  mass_per_length_kg_per_m: 1.07   # kg/m; [derived] 120 mm² CuMg × 8.9 t/m³ = 1.07 kg/m (the notes' wave-speed line uses 1.07 kg/m as an assumption; EN 50149 AC-120: 1.035–1.099 kg/m, as cited in re250_like.yaml)
  tension_N: 27000.0               # N; Re330 contact-wire tension (notes: DB project pages [src])
  bending_stiffness_Nm2: 150.0     # N·m²; assumption: as re250_like.yaml for a 120 mm² grooved wire (E ≈ 120 GPa)
messenger_wire:
  mass_per_length_kg_per_m: 1.07   # kg/m; [derived] assumption: a Bz II 120 mm² messenger (not in the notes), 120 mm² × 8.9 t/m³ = 1.07 kg/m
  tension_N: 21000.0               # N; Re330 messenger tension (notes: DB project pages [src])
  bending_stiffness_Nm2: 131.7     # N·m²; assumption: as the en50318.yaml messenger (stranded 120 mm²)
droppers:
  # m from the span's first support; re330_like.yaml's layout: its stitch droppers (5 m from each support)
  # become messenger droppers, with the 5 evenly spaced between them (notes: "5 (> 58 m)" [unsure])
  positions_m: [5.0, 13.333333333333334, 21.666666666666668, 30.0, 38.333333333333336, 46.666666666666664, 55.0]
  stiffness_tension_N_per_m: 100000.0   # N/m; assumption: as en50318.yaml
  stiffness_compression_N_per_m: 0.0    # N/m; assumption: as en50318.yaml (slack in compression)
  mass_kg: 0.0                          # kg per dropper; assumption: as en50318.yaml (clamps carry the lumped mass)
  clamp_mass_contact_kg: 0.165          # kg; assumption: as en50318.yaml
  clamp_mass_messenger_kg: 0.195        # kg; assumption: as en50318.yaml
steady_arm:
  stiffness_N_per_m: 300.0     # N/m; assumption: as en50318.yaml [unsure there]
  mass_kg: 0.0                 # kg; assumption: as en50318.yaml
  static_load: carried         # assumption: as en50318.yaml
messenger_support:
  stiffness_N_per_m: 50000.0   # N/m; assumption: as en50318.yaml
  mass_kg: 0.0                 # kg; assumption: as en50318.yaml
damping:
  type: rayleigh
  mass_coefficient_per_s: 0.0125   # 1/s; assumption: as en50318.yaml
  stiffness_coefficient_s: 0.0001  # s; assumption: as en50318.yaml
