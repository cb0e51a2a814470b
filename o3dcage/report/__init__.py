"""Run outputs: report.json / report.md / report.html, PNG renders and debug files."""
