# re250_like.yaml with a stitch (Y) wire at every support, as the real Re 250 has:
# 14 m stitch at 2.8 kN, stitch droppers 4 m from the support (../shared/docs/realistic-lines.md:
# "14 m stitch for 40–55 m spans" [unsure], 14 m stitch geometry "7 m and 4 m" [unsure],
# 2.8 kN quoted for Re250 [unsure]). The dropper layout between the stitch droppers follows
# the Re330 rule (5 evenly spaced for spans > 58 m [unsure]; assumption: Re 250 alike).
# Everything else is re250_like.yaml; its notes follow.
#
# A catenary "like" the Siemens/DB Re 250 system, for the paper's Table 7.
# The paper (seed, section 2) does not publish its catenary data. This file is
# built from public figures where we found them and from recalled nominal data
# where we did not; every recalled value is marked [unverified]. The real Re 250
# has a stitch (Y) wire at every support (re250_like.yaml: without it, stiffer near the
# supports than the real system).
name: re250_stitched_like
description: Re-250-like stitched catenary, 10 spans of 65 m, 15 kN / 15 kN, 14 m stitch wire at 2.8 kN
spans:
  number: 10            # -; assumption: same 10-span layout as the EN 50318 case, analysis on the central spans
  length_m: 65.0        # m; Re 250 standard span [unverified, recalled nominal]
encumbrance_m: 1.6      # m; Re 250 system height [unverified, recalled]; Re 200 uses 1.8 m (ZusiWiki Ezs spec)
presag_mm: 0.0          # mm; assumption: Re 250 is commonly described as built without presag [unverified]
contact_wire:
  mass_per_length_kg_per_m: 1.09   # kg/m; Ri 120 CuAg, 10.7 N/m (Norwegian catenary design tool tables); EN 50149 AC-120 is 1.035–1.099 kg/m
  tension_N: 15000.0               # N; Re 250 contact-wire tension [unverified, recalled]
  bending_stiffness_Nm2: 150.0     # N·m²; assumption: E ≈ 120 GPa on a 120 mm² grooved section (I ≈ 1.15e-9 m⁴ for the equivalent round bar) gives ≈ 140 N·m²
messenger_wire:
  mass_per_length_kg_per_m: 0.608  # kg/m; Bz II 70/19, 5.96 N/m (Norwegian catenary design tool tables)
  tension_N: 15000.0               # N; Re 250 messenger tension [unverified, recalled]
  bending_stiffness_Nm2: 100.0     # N·m²; assumption: stranded bronze, small bending stiffness
droppers:
  positions_m: [13.5, 23.0, 32.5, 42.0, 51.5]  # m; assumption: 5 droppers evenly spaced between the stitch droppers at 4 m and 61 m (Re330 rule for spans > 58 m, notes [unsure]); re250_like.yaml has 5.0, then 9.17 m spacing
  stiffness_tension_N_per_m: 100000.0   # N/m; assumption: as in EN 50318
  stiffness_compression_N_per_m: 0.0    # N/m; assumption: slack in compression
  mass_kg: 0.1                          # kg; assumption: ~1.5 m of Bz II 10 (0.054 kg/m) plus eyes
  clamp_mass_contact_kg: 0.165          # kg; assumption: as in EN 50318 / 2015 benchmark
  clamp_mass_messenger_kg: 0.195        # kg; assumption: idem
steady_arm:
  stiffness_N_per_m: 300.0     # N/m; assumption: as for EN 50318 [unsure]
  mass_kg: 1.0                 # kg; assumption: light aluminium steady arm, effective vertical mass at the wire
  static_load: carried         # assumption: as for EN 50318
messenger_support:
  stiffness_N_per_m: 50000.0   # N/m; assumption: as for EN 50318
  mass_kg: 0.0                 # kg; assumption
damping:
  type: rayleigh
  mass_coefficient_per_s: 0.0125   # 1/s; assumption: as for EN 50318
  stiffness_coefficient_s: 0.0001  # s; assumption: as for EN 50318
stitch_wire:
  mass_per_length_kg_per_m: 0.31   # kg/m; assumption: bronze 35 mm² as the ADIF C-350 stitch wire (notes [src]; 0.31 kg/m [derived])
  tension_N: 2800.0                # N; quoted for Re250 (notes [unsure])
  bending_stiffness_Nm2: 10.0      # N·m²; assumption: as re330_like.yaml (stranded 35 mm² bronze, small against the tension)
  length_m: 14.0                   # m; 14 m stitch, ends 7 m either side of the support (notes [unsure])
  dropper_offsets_m: [4.0]         # m; first dropper 4 m from the support (notes [unsure])
  clamp_mass_kg: 0.195             # kg per clamp on the messenger; assumption: like a messenger dropper clamp
