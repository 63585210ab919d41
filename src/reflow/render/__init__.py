"""numpy twins of the render shader: its colour maps (:mod:`.colormap`) and the fields
derived from the state that it draws and :mod:`reflow.io.export` writes (:mod:`.fields`)."""
