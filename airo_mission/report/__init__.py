"""The inspection report of a run or a campaign (``airo-mission report``).

:mod:`.inputs` reads a run directory, :mod:`.drawing` draws the plan view and
the chainage plots, :mod:`.builder` renders the Jinja2 templates of
``templates/`` to HTML, Markdown or (with the ``report`` extra) PDF.
"""
