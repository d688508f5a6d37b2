"""docs/accuracy.md and meso_macro/presets.json are generated from the committed study data
(bench/results/*.json, bench/README.md): rebuilding them from it gives the committed files,
and every section of the page comes from a registered study's ``render``."""

import re

from bench import accuracy_doc
from bench.studies import STUDIES, module


def _headings(text):
    return [ln for ln in text.splitlines() if ln.startswith("## ")]


def test_the_committed_accuracy_page_is_what_the_committed_results_render():
    """``markdown(results())`` (no study rerun) equals docs/accuracy.md byte for byte."""
    res = accuracy_doc.results()
    assert accuracy_doc.DOC.read_text() == accuracy_doc.markdown(res)


def test_the_presets_quoted_by_mmc_help_are_the_preset_study_rows():
    """meso_macro/presets.json equals ``presets.rows`` of bench/results/presets.json, with a
    time, a memory and an error line for every measured stage and preset."""
    res = accuracy_doc.results()
    assert accuracy_doc.PRESETS_JSON.read_text() == accuracy_doc.presets_json(res)
    rows = module("presets").rows(res["presets"])
    assert set(rows) >= {"nft", "fit"}
    for stage in rows.values():
        for entry in stage.values():
            assert set(entry) == {"error", "time_s", "mem_mb"} and entry["error"]


def test_every_section_of_the_accuracy_page_has_a_study_that_generates_it():
    """The page's ``## `` headings are, in order, the first lines of the registered studies'
    sections; each study has committed data, ``run`` and ``render``, and its section opens with
    a ``## `` heading and holds no other."""
    res = accuracy_doc.results()
    assert set(res) == set(STUDIES), "a registered study without bench/results/<name>.json"
    firsts = []
    for name, text in accuracy_doc.sections(res):
        mod = module(name)
        assert callable(mod.run) and callable(mod.render)
        assert text.startswith("## ") and len(_headings(text)) == 1, name
        firsts.append(text.splitlines()[0])
    assert _headings(accuracy_doc.DOC.read_text()) == firsts


def test_every_figure_the_page_links_is_committed():
    """Each ``![..](accuracy/<name>.png)`` of the page exists in docs/accuracy/."""
    text = accuracy_doc.DOC.read_text()
    names = re.findall(r"\]\(accuracy/([^)]+\.png)\)", text)
    assert names
    missing = [n for n in names if not (accuracy_doc.FIGS / n).is_file()]
    assert not missing
