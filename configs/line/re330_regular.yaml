# The realistic line's catenary (re330_like) on a regular layout: identical 60 m spans,
# 10 spans per tension section, no tolerances. Its spans, droppers and stitch wires are
# configs/catenary/re330_like.yaml's (60 m, 18 m stitch, 5 droppers between the stitch
# droppers at 5 m and 55 m), so its span is the catenary env's re330_like span; the line
# adds overlaps every 600 m. It is the other end of the line distribution from the
# realistic line: no span-to-span irregularity for a controller to cancel, only the
# periodic response of one span design. Figures and assumptions as in realistic.yaml.
name: re330_regular
description: Re330-like catenary as a line, identical 60 m spans, 10 spans per section, no tolerances
catenary: re330_like
length_m: 3000.0           # m; default length; assumption: a few sections, enough for an episode
sections:
  spans: 10                # -; assumption: as ideal.yaml (the 10-span test layout), 600 m sections
spans:
  design_range_m: [60.0, 60.0]   # m; as re330_like.yaml's span (Re330 spans 36-65 m [unsure])
  distribution: discrete
  values_m: [60.0]
  probabilities: [1.0]
droppers:
  layout: rules                  # gives re330_like.yaml's positions: 13.33 ... 46.67 m between the stitch droppers
  first_dropper_m: 5.0           # m; the 18 m stitch's dropper 5 m from the support, as realistic.yaml [unsure]
  between:
    - {up_to_span_m: 65.0, count: 5}   # spans > 58 m: 5 droppers, as realistic.yaml [unsure]
stitch:
  rules:
    - {min_span_m: 55.0, length_m: 18.0, dropper_offsets_m: [5.0]}   # 18 m stitch for 55-65 m spans, as realistic.yaml [unsure]
presag:
  mm: 0.0                  # mm; as re330_like.yaml's presag_mm (laid without presag, assumption there)
  definition: parabola
overlaps:
  spans: 3                 # -; assumption: the shortest common overlap (3-5 spans, shared/docs/realistic-lines.md)
  raise_at_support_m: 0.05 # m; as realistic.yaml (assumption there)
  raise_at_anchor_m: 0.5   # m; as realistic.yaml (assumption there)
tolerances: null           # regular: no installation errors
