"""Rendering the paper report: ``verdict`` (the rules for "reproduced: yes / no / tie / missing",
applied by one function) and ``document`` (blocks rendered to Markdown and to one self-contained
HTML page)."""
from pysweep.app.report.document import Bullets, Document, Figure, Heading, Para, Table, to_html, to_markdown, write
from pysweep.app.report.verdict import OUTCOMES, RULES, Value, Verdict, boolean, verdict

__all__ = ["Bullets", "Document", "Figure", "Heading", "OUTCOMES", "Para", "RULES", "Table", "Value", "Verdict",
           "boolean", "to_html", "to_markdown", "verdict", "write"]
