"""Figures, the HTML report, the cascade diagram and the 3-D animations."""
