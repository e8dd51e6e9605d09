"""The screens of the interactive session: question, finish, replay and help."""
