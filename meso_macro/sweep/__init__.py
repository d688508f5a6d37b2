"""Sweeps: many variants of one scene run by Snakemake over the ``mmc`` stages.

:mod:`.spec` reads a sweep file into a plan (variants, shared artifacts, the ``--set`` lines of
each job); :mod:`.run` hands the plan to the Snakefile shipped beside this module and runs
Snakemake; :mod:`.collect` reads the artifacts back into one row per variant
(``summary.csv``); :mod:`.report` adds the Markdown table and the trend figures
(``mmc report``).  Nothing here imports Snakemake at module level: it runs as a subprocess.
"""
