/* commands.h — the polydep CLI's subcommands, one file each (cli/cmd_NAME.c).
 * Each takes argc/argv with argv[0] the command's name and returns the process exit status
 * (0 ok, 1 failure, 2 usage error). Add the prototype here and one line to the table in polydep.c. */
#ifndef PD_COMMANDS_H
#define PD_COMMANDS_H

int pd_cmd_version(int argc, char **argv);
int pd_cmd_nozzle(int argc, char **argv);
int pd_cmd_coverage(int argc, char **argv);
int pd_cmd_impact(int argc, char **argv);
int pd_cmd_map(int argc, char **argv);
int pd_cmd_merge(int argc, char **argv);
int pd_cmd_stress_strain(int argc, char **argv);
int pd_cmd_calibrate(int argc, char **argv);
int pd_cmd_critical_velocity(int argc, char **argv);
int pd_cmd_eta_interval(int argc, char **argv);

#endif
