# A Re330-like high-speed line: anchored tension sections of stitched spans that meet at
# overlaps, non-identical spans, installation tolerances. Figures from
# shared/docs/realistic-lines.md ([src]/[unsure] there); every other value says
# "assumption: why". Geometry conventions: cpvt_env/line.py.
name: realistic
description: Re330-like line, stitched 45-65 m spans, 1.2-1.6 km tension sections, 3-5 span overlaps, tolerances on
catenary: re330_like
length_m: 5000.0           # m; default length; assumption: a few sections, enough for an episode
sections:
  length_m: [1200.0, 1600.0]   # m; tension-section length 1200 m (Spain) .. 1500 m (German rule) .. 1600 m (Norway) [src/unsure]
spans:
  design_range_m: [45.0, 65.0] # m; Re330 spans 36-65 m [unsure]; assumption: open high-speed line, none below 45 m
  distribution: discrete
  # assumption: mostly the standard 65 m span on open line, shorter spans at curves/structures; mix chosen, not measured
  values_m:      [45.0, 50.0, 55.0, 60.0, 65.0]
  probabilities: [0.05, 0.10, 0.15, 0.20, 0.50]
  repeat_probability: 0.6      # -; assumption: runs of equal spans, as on built lines
  max_neighbour_ratio: 1.25    # -; assumption: adjacent spans within 25 % (common design practice; no source read)
droppers:
  layout: rules
  first_dropper_m: 5.0         # m; span end without a stitch wire (anchors); as the 18 m stitch's first dropper [unsure]
  between:                     # droppers between the end (stitch) droppers, evenly spaced [unsure]
    - {up_to_span_m: 44.0, count: 3}   # spans 36-44 m
    - {up_to_span_m: 58.0, count: 4}   # spans 44-58 m
    - {up_to_span_m: 65.0, count: 5}   # spans > 58 m
stitch:
  rules:                       # by the shorter span either side of the support; none below 44 m [unsure]
    - {min_span_m: 44.0, length_m: 14.0, dropper_offsets_m: [4.0]}   # 14 m stitch: ends +-7 m, dropper 4 m from the support
    - {min_span_m: 55.0, length_m: 18.0, dropper_offsets_m: [5.0]}   # 18 m stitch: ends +-9 m, dropper 5 m from the support
presag:
  fraction_of_span: 0.0005     # -; assumption: span/2000 (30 mm at 60 m); Re330 presag figure not found
  definition: droppers         # zero at the first and last dropper of the span (stitch droppers included)
overlaps:
  spans: [3, 4, 5]             # -; 3-5 spans [src, realistic-lines.md]; drawn uniformly per overlap (assumption)
  raise_at_support_m: 0.05     # m; assumption: rise at the first mast past the crossing (parabola from the crossing; more needs a push-down dropper at 27 kN)
  raise_at_anchor_m: 0.5       # m; assumption: its height at the anchor mast (published figures not found)
tolerances:
  span_length_m: [-2.0, 1.0]   # m; realised minus design span, uniform; construction tolerance +1/-2 m [unsure]
  dropper_position_sigma_m: 0.1  # m; Gaussian; Song et al. 2021 model it as Gaussian, sigma not readable; assumption: 0.1 m
  contact_wire_height:         # one smooth random profile per section (its own wire), sampled at every support and dropper
    # Song et al. 2021 model the vertical deviation by a PSD, coefficients not readable; assumption: Gaussian-correlated
    # process, one-sided PSD G(k) = sigma^2 ell sqrt(2/pi) exp(-(k ell)^2/2), k in rad/m (cpvt_env/line.py)
    model: psd
    sigma_m: 0.01              # m; assumption: RMS 10 mm, a third of the +-30 mm band (no measured RMS read)
    correlation_length_m: 30.0 # m; assumption: deviations vary over spans, not dropper to dropper: droppers only pull, so
                               # at 27 kN the rms curvature sqrt(3) sigma/ell^2 is kept at 5 % of the wire's m g / T
    limit_m: 0.03              # m; +-30 mm maintenance band (Bane NOR, systems after 2016) [src; +-30 mm derived]
  tension_pct: 2.0             # %; uniform +-2 % per section and wire, per stitch wire; assumption: tensioning-device error
  steady_arm_scale_pct: 10.0   # %; uniform +-10 % per support on the steady-arm stiffness; assumption: fitting scatter
