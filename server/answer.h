/* answer.h — the answers that the query routes (predict.c, powder.c, api.c) share: 202 Accepted with the
 * job's Location, 503 when the interactive queue is full, one failed item of a batch, and the Retry-After
 * they carry. */
#ifndef PD_ANSWER_H
#define PD_ANSWER_H
#include <cjson/cJSON.h>
#include "http.h"

struct pd_server;

/* The 202 document {job_id, state, progress, location}, and the answer with Location and Retry-After. */
cJSON *pd_answer_accepted_doc(const char *job_id, const char *state, double progress);
enum MHD_Result pd_answer_accepted(pd_request *req, const char *job_id, const char *state, double progress);
/* 503 + Retry-After: the interactive queue is full. */
enum MHD_Result pd_answer_full(pd_request *req);
/* A job that could not be stored: 507 when the disk is full, else 503; Retry-After; why says what SQLite or
 * the storage probe reported. */
enum MHD_Result pd_answer_unstored(pd_request *req, int disk_full, const char *why);
/* One failed item of a batch: {"status": s, "problem": {...}}. */
cJSON *pd_answer_item_problem(unsigned status, const char *field, const char *detail);
/* Seconds a client should wait before retrying, from queue depth and mean solve time. */
int pd_answer_retry_after_s(const struct pd_server *srv);

#endif
