% mirrorstim_trial  A mirrorstim controller in MATLAB: hello, load, arm, play one trial, wait for its end.
%
%   mirrorstim_trial('tcp://127.0.0.1:5555', 'tcp://127.0.0.1:5556', 'grasp-01')
%
% UNTESTED IN MATLAB: no MATLAB licence runs this project's tests. The same trial in GNU Octave,
% examples/octave/mirrorstim_trial.m (octave-zeromq), is run by the test suite against a real presenter;
% this file will not run in Octave (no `import`, no Java classes by dotted name there).
%
% MATLAB has no ZeroMQ of its own; this uses JeroMQ, the pure-Java ZeroMQ, through MATLAB's Java bridge.
% It needs JeroMQ 0.5.3 (Maven Central: org.zeromq:jeromq:0.5.3, the file jeromq-0.5.3.jar), or another
% 0.5.x: `SocketType` appeared in 0.5.0, so the 0.3.6 that Debian packages (libjeromq-java) does not do.
% Add it once per session: javaaddpath('jeromq-0.5.3.jar'). The protocol is protocol/PROTOCOL.md: one
% JSON frame per request on a DEALER socket (the reply carries the request's id), two frames (topic,
% JSON) per event on a SUB socket. jsonencode/jsondecode (R2016b or later) do the JSON. On success it
% prints one line; any failure (a refusal, a timeout, anything else) stops it with its own message.
function result = mirrorstim_trial(commands, events, stimulus)
    import org.zeromq.*
    context = ZContext();
    cleanup = onCleanup(@() context.close());
    dealer = context.createSocket(SocketType.DEALER);
    sub = context.createSocket(SocketType.SUB);
    dealer.setReceiveTimeOut(2000);
    sub.setReceiveTimeOut(100);
    sub.subscribe(java.lang.String(''));  % every topic: an empty prefix, as a Java string (not an empty array)
    dealer.connect(commands);
    sub.connect(events);
    next_id = 0;
    function reply = request(fields)
        % one request, its reply (other ids are late replies to earlier requests and are skipped)
        next_id = next_id + 1;
        fields.v = 1;
        fields.id = next_id;
        dealer.send(jsonencode(fields));
        while true
            text = dealer.recvStr();
            if isempty(text)
                error('mirrorstim:timeout', 'no reply to %s', fields.cmd);
            end
            reply = jsondecode(char(text));
            if reply.id == next_id, break; end
        end
        if ~reply.ok
            error('mirrorstim:refused', '%s refused (%s): %s', fields.cmd, reply.error.code, reply.error.message);
        end
    end
    function body = next_event(topic, accept, timeout_s)
        % the next event on `topic` whose body `accept` takes; [] when none came within timeout_s
        started = tic;
        while toc(started) < timeout_s
            name = sub.recvStr();  % null after the 100 ms receive timeout: go on waiting
            if isempty(name), continue; end
            body = jsondecode(char(sub.recvStr()));
            if strcmp(char(name), topic) && accept(body), return; end
        end
        body = [];
    end
    function body = wait_event(topic, accept, timeout_s)
        % the same, an error when none came
        body = next_event(topic, accept, timeout_s);
        if isempty(body), error('mirrorstim:timeout', 'no %s event within %g s', topic, timeout_s); end
    end
    live = false;
    for attempt = 1:50  % hello until its log event arrives: the subscription is then live
        request(struct('cmd', 'hello', 'client', 'matlab-controller'));
        if ~isempty(next_event('log', @(e) contains(e.message, 'matlab-controller'), 0.2))
            live = true;
            break;
        end
    end
    if ~live
        error('mirrorstim:timeout', 'no log event for matlab-controller: the event subscription never came up');
    end
    loading = request(struct('cmd', 'load', 'stimulus', stimulus));
    if strcmp(loading.result.state, 'loading')
        loaded = wait_event('stimulus.loaded', @(e) strcmp(e.stimulus, stimulus), 60);
        if ~loaded.ok, error('mirrorstim:load', '%s', loaded.error_message); end
    end
    request(struct('cmd', 'arm', 'stimulus', stimulus, 'trial_id', 'matlab-1'));
    request(struct('cmd', 'play', 'trial_id', 'matlab-1'));
    result = wait_event('trial.end', @(e) strcmp(e.trial_id, 'matlab-1'), 600);
    fprintf('trial matlab-1: %d frames shown, %d missed refreshes, %s\n', ...
            result.frames_shown, result.missed_refreshes, result.reason);
end
