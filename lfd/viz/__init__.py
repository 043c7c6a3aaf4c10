"""Viewing saved runs: ``lfd-view`` (:mod:`lfd.viz.view`), clips rebuilt from artefacts
(:mod:`lfd.viz.clips`), the frames' times (:mod:`lfd.viz.timeline`), the viewer (:mod:`lfd.viz.player`),
offscreen frames and video (:mod:`lfd.viz.offscreen`) rendered in a child process (:mod:`lfd.viz.render`)."""
