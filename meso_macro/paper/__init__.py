"""The paper's study (Ozaki et al. 2020) as one report: ``make paper``'s artifacts, read back.

``python -m meso_macro.paper DIR`` writes ``DIR/report.md`` from the artifacts ``make paper``
writes into DIR (:mod:`meso_macro.paper.report`); :mod:`meso_macro.paper.tendencies` decides
the paper's seven stated tendencies from their numbers, and :mod:`meso_macro.paper.nft_figures`
reads every level's mesoscale figures with their estimated errors.  ``mmc report`` (a sweep's
tables and trends) is :mod:`meso_macro.sweep.report`, not this.
"""
