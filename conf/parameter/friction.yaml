# Sweep the friction: parameter.bin=k picks the centre of bin k of parameter.n_bins; parameter.value=x picks x.
defaults:
  - /schema/parameter@_here_

name: friction
