# beexp figures: the tables and figures of thesis §5 from the result store, into `out`.
# Examples:  beexp figures
#            beexp figures store.root=runs out=analysis reference=alpha_0.2
#            beexp figures snapshot.method=alpha_5.0 snapshot.episode=3
# Every key and its default is beexp.analysis.config.FiguresSchema (beexp figures --cfg job
# prints them); this file holds only what differs from it: nothing.
defaults:
  - figures_schema
  - _self_
