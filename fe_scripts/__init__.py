"""The Evolver command scripts and their effect blocks (Jinja), shipped inside the installed
package as ``evolver_wrap.fe_scripts`` (see pyproject.toml); edit them here."""
