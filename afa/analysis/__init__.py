"""The attention analysis: frames (``frames``), robot/object masks from the simulator or SAM2 (``masks``,
``sam2``), attention metrics (``attention``, ``metrics``), their correlation with OOD success
(``correlations``) and the figures (``figures``)."""
