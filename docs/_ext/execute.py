"""Executed examples: ``runpython`` and ``runcommand`` run while the site is built.

A page's ``runpython`` blocks share one namespace, in the order they appear, and run
in a fresh temporary directory (so the files an example writes land there, not in
the checkout).  The block is shown as Python code followed by what it printed.  An
exception fails the build (a warning, and CI builds with ``-W``), so an example that
no longer matches the library cannot stay published.

tests/system/test_readme_api.py runs the Python API page's blocks under pytest.

``runcommand`` runs one ``singscan`` command line (the checkout's package, from the
checkout's root, so ``robots/ur5.yaml`` resolves) and shows it as a console session;
a return code other than ``:returncode:`` (default 0) fails the build.
"""

from __future__ import annotations

import contextlib
import io
import os
import shlex
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[2]


class RunPython(Directive):
    """Run the block's Python code; show the code and its standard output."""

    has_content = True
    option_spec = {"hide-output": directives.flag, "hide-code": directives.flag}

    def run(self) -> list[nodes.Node]:
        env = self.state.document.settings.env
        code = "\n".join(self.content)
        # One namespace and one working directory per page read (temp_data is per document).
        state = env.temp_data.setdefault("runpython", {})
        if "namespace" not in state:
            state["namespace"] = {"__name__": f"docs.{env.docname.replace('/', '.')}"}
            state["cwd"] = tempfile.mkdtemp(prefix="singscan-docs-")
        out = io.StringIO()
        here = os.getcwd()
        failed = None
        try:
            os.chdir(state["cwd"])
            with contextlib.redirect_stdout(out):
                exec(compile(code, f"{env.docname}.md:{self.lineno}", "exec"), state["namespace"])
        except Exception:  # noqa: BLE001 (any failure of an example fails the build)
            failed = traceback.format_exc()
        finally:
            os.chdir(here)
        result: list[nodes.Node] = []
        if "hide-code" not in self.options:
            block = nodes.literal_block(code, code, language="python")
            block["classes"].append("runpython-code")
            result.append(block)
        text = out.getvalue()
        if failed is not None:
            logger.warning(
                "example failed:\n%s", failed, location=(env.docname, self.lineno), type="runpython"
            )
            text += failed
        if text.strip() and "hide-output" not in self.options:
            output = nodes.literal_block(text, text, language="text")
            output["classes"].append("runpython-output")
            result.append(output)
        return result


class RunCommand(Directive):
    """Run one ``singscan …`` command line; show it and what it printed."""

    has_content = True
    option_spec = {"returncode": directives.nonnegative_int}

    def run(self) -> list[nodes.Node]:
        env = self.state.document.settings.env
        line = " ".join(self.content).strip()
        words = shlex.split(line)
        if not words or words[0] != "singscan":
            raise self.error(f"runcommand runs singscan commands, not {line!r}")
        expected = self.options.get("returncode", 0)
        child_env = dict(os.environ, COLUMNS="88", TERM="dumb")
        child_env["PYTHONPATH"] = os.pathsep.join(
            [str(REPO / "src"), *filter(None, [os.environ.get("PYTHONPATH")])]
        )
        done = subprocess.run(
            [sys.executable, "-m", "singscan.cli", *words[1:]],
            cwd=REPO,
            env=child_env,
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        text = f"$ {line}\n{done.stdout}{done.stderr}"
        if done.returncode != expected:
            logger.warning(
                "command exited %d, not %d: %s\n%s",
                done.returncode,
                expected,
                line,
                done.stderr,
                location=(env.docname, self.lineno),
                type="runcommand",
            )
        if expected:
            text += f"$ echo $?\n{done.returncode}\n"
        block = nodes.literal_block(text, text, language="console")
        block["classes"].append("runcommand")
        return [block]


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("runpython", RunPython)
    app.add_directive("runcommand", RunCommand)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
