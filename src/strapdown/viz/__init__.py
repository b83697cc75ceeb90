"""Viewers: what both draw (:mod:`.scene`, :mod:`.assets`), the rerun log stream
(:mod:`.rerun_view`) and the viser web scene (:mod:`.viser_app`).  They depend on
the engine; the engine never imports them."""
