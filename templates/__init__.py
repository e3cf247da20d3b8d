"""The Evolver datafile templates (Jinja), shipped inside the installed package as
``evolver_wrap.templates`` (see pyproject.toml); edit them here."""
