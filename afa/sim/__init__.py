"""The simulated worlds: MetaWorld (``afa.sim.metaworld``), the stages that record demonstrations in them
(``afa.sim.demos``) and draw their scenes (``afa.sim.scenes``), and the headless GL set-up they share
(``afa.sim.gl``)."""
