/* Shared declarations of the command-line program. */
#ifndef DYNACC_CLI_H
#define DYNACC_CLI_H

#define CLI_EXIT_USAGE 2

typedef struct cli_command {
  const char *name;
  int (*run)(int argc, char **argv);  /* argv[0] is the command name; returns the exit status */
  const char *summary;
} cli_command;

const cli_command *cli_commands(int *n);

int cmd_help(int argc, char **argv);

#endif
