/*
 * A mirrorstim controller in C over plain libzmq: hello, load, arm, play one trial, wait for its end.
 *
 *     cc examples/c/controller.c -o controller -lzmq
 *     ./controller tcp://127.0.0.1:5555 tcp://127.0.0.1:5556 grasp-01
 *
 * The protocol is protocol/PROTOCOL.md: a request is one JSON frame on a DEALER socket, the reply
 * carries the request's id; events are two frames (topic, JSON) on a SUB socket. JSON is written with
 * snprintf and read with strstr here, to keep the example free of a JSON library; a real controller
 * would use cJSON or jansson. Exit status 0 when the trial completed, 1 otherwise.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zmq.h>

#define MAX_MESSAGE 65536

static char reply[MAX_MESSAGE + 1];

/* Send one request and wait (up to timeout_ms) for the reply with the same id; 0 on an ok reply. */
static int request(void *dealer, int id, const char *fields, int timeout_ms) {
    char body[1024];
    snprintf(body, sizeof body, "{\"v\":1,\"id\":%d,%s}", id, fields);
    if (zmq_send(dealer, body, strlen(body), 0) < 0) return -1;
    char want[32];
    snprintf(want, sizeof want, "\"id\":%d,", id);
    for (;;) {
        zmq_pollitem_t item = {dealer, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&item, 1, timeout_ms) <= 0) { fprintf(stderr, "no reply to: %s\n", body); return -1; }
        int n = zmq_recv(dealer, reply, MAX_MESSAGE, 0);
        if (n < 0) return -1;
        reply[n < MAX_MESSAGE ? n : MAX_MESSAGE] = '\0';
        if (strstr(reply, want) == NULL) continue;  /* a late reply to an earlier request */
        if (strstr(reply, "\"ok\":true") == NULL) { fprintf(stderr, "refused: %s\n", reply); return 1; }
        return 0;
    }
}

/* Wait for an event whose topic is exactly `topic` and whose body contains `needle`; 0 when it came.
   A timeout is said on stderr unless `quiet` (a poll that may well come back empty, as the handshake's). */
static int wait_event(void *sub, const char *topic, const char *needle, int timeout_ms, int quiet) {
    char name[64];
    for (;;) {
        zmq_pollitem_t item = {sub, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&item, 1, timeout_ms) <= 0) {
            if (!quiet) fprintf(stderr, "no %s event within %d ms\n", topic, timeout_ms);
            return -1;
        }
        int n = zmq_recv(sub, name, sizeof name - 1, 0);
        if (n < 0) return -1;
        name[n < (int)sizeof name - 1 ? n : (int)sizeof name - 1] = '\0';
        n = zmq_recv(sub, reply, MAX_MESSAGE, 0);
        if (n < 0) return -1;
        reply[n < MAX_MESSAGE ? n : MAX_MESSAGE] = '\0';
        if (strcmp(name, topic) == 0 && strstr(reply, needle) != NULL) return 0;
    }
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s COMMANDS_ENDPOINT EVENTS_ENDPOINT STIMULUS\n", argv[0]);
        return 2;
    }
    const char *stimulus = argv[3];
    void *context = zmq_ctx_new();
    void *dealer = zmq_socket(context, ZMQ_DEALER);
    void *sub = zmq_socket(context, ZMQ_SUB);
    int linger = 0, status = 1;
    zmq_setsockopt(dealer, ZMQ_LINGER, &linger, sizeof linger);
    zmq_setsockopt(sub, ZMQ_LINGER, &linger, sizeof linger);
    zmq_setsockopt(sub, ZMQ_SUBSCRIBE, "", 0);
    if (zmq_connect(dealer, argv[1]) != 0 || zmq_connect(sub, argv[2]) != 0) {
        fprintf(stderr, "cannot connect: %s\n", zmq_strerror(zmq_errno()));
        goto done;
    }
    char fields[512], loaded[256], trial[128];
    /* hello until its log event arrives: the subscription is then live and no event is missed */
    int live = 0;
    for (int id = 1; id <= 50 && !live; ++id) {
        if (request(dealer, id, "\"cmd\":\"hello\",\"client\":\"c-controller\"", 2000) != 0) goto done;
        live = wait_event(sub, "log", "c-controller", 100, 1) == 0;
    }
    if (!live) { fprintf(stderr, "no log event for c-controller: the event subscription never came up\n"); goto done; }
    snprintf(fields, sizeof fields, "\"cmd\":\"load\",\"stimulus\":\"%s\"", stimulus);
    if (request(dealer, 100, fields, 5000) != 0) goto done;
    snprintf(loaded, sizeof loaded, "\"stimulus\":\"%s\",\"ok\":true", stimulus);
    if (strstr(reply, "\"state\":\"loading\"") != NULL && wait_event(sub, "stimulus.loaded", loaded, 60000, 0) != 0) goto done;
    snprintf(fields, sizeof fields, "\"cmd\":\"arm\",\"stimulus\":\"%s\",\"trial_id\":\"c-1\"", stimulus);
    if (request(dealer, 101, fields, 5000) != 0) goto done;
    if (request(dealer, 102, "\"cmd\":\"play\",\"trial_id\":\"c-1\"", 5000) != 0) goto done;
    snprintf(trial, sizeof trial, "\"trial_id\":\"c-1\"");
    if (wait_event(sub, "trial.end", trial, 60000, 0) != 0) goto done;
    printf("trial.end %s\n", reply);
    status = strstr(reply, "\"reason\":\"completed\"") != NULL ? 0 : 1;
done:
    zmq_close(dealer);
    zmq_close(sub);
    zmq_ctx_term(context);
    return status;
}
