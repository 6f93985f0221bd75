"""make refresh's tools: the notebook runner (viz.refresh) waits in short polls and stores
what the stamped run times are read from."""

from __future__ import annotations

import asyncio
import json
from queue import Empty

import nbformat
import pytest

from ellipse_planner.viz import refresh
from ellipse_planner.viz.durations import cell_seconds, notebook_seconds, say, stamp, stated


def test_polling_waits_in_short_steps_until_a_message_or_the_deadline(monkeypatch):
    monkeypatch.setattr(refresh, "POLL", 0.01)
    calls = []

    async def get_msg(timeout=None):
        calls.append(timeout)
        if len(calls) < 4:
            raise Empty
        return {"msg": len(calls)}

    poll = refresh._polling(get_msg)
    assert asyncio.run(poll(timeout=None)) == {"msg": 4}  # a blocking wait: polls until one
    assert all(t is not None and t <= 0.01 for t in calls)

    async def never(timeout=None):
        await asyncio.sleep(timeout)
        raise Empty

    with pytest.raises(Empty):  # a wait with a timeout still ends at it
        asyncio.run(refresh._polling(never)(timeout=0.05))


def test_execute_notebook_stores_outputs_timings_and_widget_state(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("Intro: 0 s in the stored run."),
        nbformat.v4.new_code_cell("import ipywidgets as w\ns = w.IntSlider(3)\ns"),
        nbformat.v4.new_markdown_cell("Next: 0 s in the stored run."),
        nbformat.v4.new_code_cell("import time\ntime.sleep(0.3)\nprint(6 * 7)"),
    ]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    path = tmp_path / "tiny.ipynb"
    nbformat.write(nb, path)
    refresh.execute_notebook(path, timeout=120)
    ran = json.loads(path.read_text())
    code = [c for c in ran["cells"] if c["cell_type"] == "code"]
    assert [c["execution_count"] for c in code] == [1, 2]
    assert "42" in "".join(code[1]["outputs"][0]["text"])
    assert cell_seconds(code[1]) >= 0.3 and notebook_seconds(ran) >= 0.3
    state = ran["metadata"]["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    view = code[0]["outputs"][0]["data"]["application/vnd.jupyter.widget-view+json"]
    assert view["model_id"] in state  # the panel renders on open, from this state
    stamp([path])
    assert [m[0] for _, m, _ in stated(json.loads(path.read_text()))] == [
        f"{say(notebook_seconds(ran))} in the stored run",
        f"{say(cell_seconds(code[1]))} in the stored run"]
