"""Matplotlib drawings of plans, shared by ``mobman-plan --plot`` and the review tool.

Plain functions that take arrays and a matplotlib ``Axes`` and draw on it; they never
create windows or choose a backend. Build figures with ``matplotlib.figure.Figure`` (no
pyplot) and ``Figure.savefig``, which renders with Agg, so no display is needed.

- :mod:`.convergence`: cost against generation (the paper's left-hand plots).
- :mod:`.scene`: the motion seen from above (the paper's right-hand plots).
- :mod:`.axes`: the labels, title, grid and legend every single-panel figure ends with
  (the review's figures too).
"""
