"""LeRobot datasets in and out: sim demos exported as LeRobot datasets, real datasets imported as demos,
offline evaluation of policies on held-out real episodes. Deployment on a robot is ``afa.deploy``."""
