"""The interactive session in the terminal (Textual). Entry point: `make_app`."""
