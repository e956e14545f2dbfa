"""Real robots through LeRobot: dataset import (``importer``, ``source``) and export (``export``), offline
evaluation on held-out episodes (``offline``) and deployment on an arm (``deploy``,
``python -m afa.robots.deploy``)."""
