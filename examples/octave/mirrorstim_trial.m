% mirrorstim_trial  A mirrorstim controller in GNU Octave: hello, load, arm, play one trial, wait for its end.
%
%   octave-cli --quiet --no-history --eval "mirrorstim_trial('tcp://127.0.0.1:5555', 'tcp://127.0.0.1:5556', 'grasp-01');"
%
% The same trial as examples/matlab/, over octave-zeromq (Debian: apt-get install octave octave-zeromq;
% elsewhere: pkg install -forge zeromq), with Octave's own jsonencode/jsondecode (Octave 7 or later).
% The protocol is protocol/PROTOCOL.md: one JSON frame per request on a DEALER socket (the reply carries
% the request's id), two frames (topic, JSON) per event on a SUB socket. Prints one line on stdout for
% the trial's end and nothing on stderr; any failure (a refusal, a timeout) stops it with its message
% (octave then exits with status 1). The test suite runs it against a served presenter. (`--no-history`:
% Octave 7 otherwise prints "error: ignoring const execution_exception& while preparing to exit" on
% exit where it cannot save its history, as in a container without a writable home; `octave-cli`, the
% build without Qt: `octave --no-gui` still starts Qt where there is a display, which warns on stderr
% about XDG_RUNTIME_DIR on a machine without a login session.)
function result = mirrorstim_trial(commands, events, stimulus)
    pkg load zeromq
    link.dealer = zmq_socket(ZMQ_DEALER);
    link.sub = zmq_socket(ZMQ_SUB);
    cleanup = onCleanup(@() close_link(link));
    zmq_setsockopt(link.sub, ZMQ_SUBSCRIBE, '');
    zmq_connect(link.dealer, commands);
    zmq_connect(link.sub, events);
    link.next_id = 0;
    % hello until its log event arrives: the subscription is then live and no event is missed
    live = false;
    for attempt = 1:50
        [link, ~] = request(link, struct('cmd', 'hello', 'client', 'octave-controller'));
        if ~isempty(wait_event(link, 'log', @(e) ~isempty(strfind(e.message, 'octave-controller')), 0.2))
            live = true;
            break;
        end
    end
    if ~live
        error('mirrorstim:timeout', 'no log event for octave-controller: the event subscription never came up');
    end
    [link, loading] = request(link, struct('cmd', 'load', 'stimulus', stimulus));
    if strcmp(loading.result.state, 'loading')
        loaded = wait_event(link, 'stimulus.loaded', @(e) strcmp(e.stimulus, stimulus), 60);
        if isempty(loaded)
            error('mirrorstim:timeout', 'no stimulus.loaded event for %s within 60 s', stimulus);
        elseif ~loaded.ok
            error('mirrorstim:load', 'load %s: %s', stimulus, loaded.error_message);
        end
    end
    [link, ~] = request(link, struct('cmd', 'arm', 'stimulus', stimulus, 'trial_id', 'octave-1'));
    [link, ~] = request(link, struct('cmd', 'play', 'trial_id', 'octave-1'));
    result = wait_event(link, 'trial.end', @(e) strcmp(e.trial_id, 'octave-1'), 600);
    if isempty(result)
        error('mirrorstim:timeout', 'no trial.end event for octave-1 within 600 s');
    end
    printf('trial octave-1: %d frames shown, %d missed refreshes, %s\n', ...
           result.frames_shown, result.missed_refreshes, result.reason);
end

function [link, reply] = request(link, fields)
    % one request and its reply (other ids are late replies to earlier requests and are skipped)
    link.next_id = link.next_id + 1;
    fields.v = 1;
    fields.id = link.next_id;
    zmq_send(link.dealer, jsonencode(fields));
    while true
        if ~zmq_poll(link.dealer, 2000)
            error('mirrorstim:timeout', 'no reply to %s within 2 s', fields.cmd);
        end
        reply = jsondecode(char(zmq_recv(link.dealer, 65536)));
        if reply.id == link.next_id, break; end
    end
    if ~reply.ok
        error('mirrorstim:refused', '%s refused (%s): %s', fields.cmd, reply.error.code, reply.error.message);
    end
end

function body = wait_event(link, topic, accept, timeout_s)
    % the next event on `topic` whose body `accept` takes; [] when none came within timeout_s
    started = tic;
    while toc(started) < timeout_s
        left_ms = max(1, round((timeout_s - toc(started)) * 1000));
        if ~zmq_poll(link.sub, left_ms), break; end
        name = char(zmq_recv(link.sub, 256));
        body = jsondecode(char(zmq_recv(link.sub, 65536)));
        if strcmp(name, topic) && accept(body), return; end
    end
    body = [];
end

function close_link(link)
    zmq_close(link.dealer);
    zmq_close(link.sub);
end
