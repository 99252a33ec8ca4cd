"""Analysis of the result store: the tables and figures of thesis §5 (``beexp figures``).

Reads only the store (:mod:`beexp.experiment.store`) and writes into an output folder.

| module | owns | thesis |
| --- | --- | --- |
| :mod:`~beexp.analysis.stats` | Wilson, bootstrap, Wilcoxon, logistic fit, ECDF, smoothing | §5.3 |
| :mod:`~beexp.analysis.data` | reading and selecting runs, episodes, decisions, training | §5.1 |
| :mod:`~beexp.analysis.tables` | method comparison, paired tests, time to coverage | Table 5.1 |
| :mod:`~beexp.analysis.schedule` | α composition per step bin and its logistic trend | Fig. 5.5 |
| :mod:`~beexp.analysis.agreement` | pairwise agreement of α choices | Fig. 4.2 |
| :mod:`~beexp.analysis.training` | training and ablation curves | Fig. 5.2, 5.3, 5.6 |
| :mod:`~beexp.analysis.figures` | matplotlib figures of the above | Fig. 5.4, 5.5, … |
| :mod:`~beexp.analysis.snapshot` | replaying a stored episode, pictures and GIF | Fig. 2.1 |
| :mod:`~beexp.analysis.output` | Markdown/LaTeX/CSV tables, figure files, atomic publishing | |
| :mod:`~beexp.analysis.report` | ``report.md`` | |
| :mod:`~beexp.analysis.config` | the ``conf/figures.yaml`` schema and composition | |
| :mod:`~beexp.analysis.pipeline` | every analysis in order | |
| :mod:`~beexp.analysis.sections` | report sections: α mix, training, snapshot | Fig. 5.2–5.6 |
| :mod:`~beexp.analysis.app` | ``main(argv)``, the ``beexp figures`` entry point | |
"""
