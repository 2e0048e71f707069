# The EN 50318 reference catenary as a line: identical 60 m spans, 10 spans per tension
# section, no tolerances. A 600 m line (the default) is one section and exactly today's
# en50318 model: supports 0..600 m every 60 m, the config's dropper positions, zero heights.
# Longer lines chain such sections with 3-span overlaps (geometry: cpvt_env/line.py).
name: ideal
description: EN 50318 catenary as a line, identical 60 m spans, 10 spans per section, no tolerances
catenary: en50318
length_m: 600.0            # m; default length: one 10-span section = the EN 50318 case
sections:
  spans: 10                # -; the EN 50318 reference model's 10 spans
spans:
  design_range_m: [60.0, 60.0]
  distribution: discrete
  values_m: [60.0]         # m; EN 50318 span
  probabilities: [1.0]
droppers:
  layout: catenary         # the catenary config's droppers.positions_m in every span
stitch: null               # EN 50318 is a simple catenary
presag:
  mm: 0.0                  # mm; as en50318's presag_mm (0)
  definition: parabola
overlaps:
  spans: 3                 # -; assumption: the shortest common overlap (3-5 spans, shared/docs/realistic-lines.md)
  raise_at_support_m: 0.15 # m; assumption: published overlap figures not found (realistic-lines.md); chosen
  raise_at_anchor_m: 0.5   # m; assumption: idem
tolerances: null           # ideal: no installation errors
