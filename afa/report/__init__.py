"""The study's results: success tables with intervals (``afa.report.tables``) and Fig. 4
(``afa.report.figures``)."""
