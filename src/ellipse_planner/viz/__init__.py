"""Drawing and display: every figure (``figures``), the notebook studies' figures
(``study_figures``), the slider panels (``panels``) and tables (``tables``).  Imports the core
and ``studies``; nothing in the core imports it."""
