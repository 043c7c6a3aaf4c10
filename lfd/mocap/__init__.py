"""Motion-capture ingestion: readers (``demos`` kind; the marker layout is ``lfd.world.markers``), the SE(3)
pose filters (``filter`` kind), fault handling, gap filling, quality reports and plots."""
