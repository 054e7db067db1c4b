"""What a run is judged by: :mod:`~helifmu.report.metrics` (the step-response numbers) and
:mod:`~helifmu.report.figure` (the figure of a run)."""
