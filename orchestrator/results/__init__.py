"""Results: the folder a sweep or tuning writes (:mod:`.schema` its file names and manifest reader,
:mod:`.folder` the writer, :mod:`.outcome` what a run produced), and what reads a finished folder:
:mod:`.report` (plots, report.html) and :mod:`.mat` (the .mat export). Imports the study, engine and
system layers, never the runs."""

__all__: list[str] = []
