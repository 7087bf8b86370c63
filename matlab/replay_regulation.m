% Replay the paper's regulation through the MEX function and compare every command with the
% one the Rust simulator recorded at the same state and time (the fixture
% flight-image/fixtures/paper_regulation_head.csv: the first 100 control periods of
% `sms-sim run scenarios/paper_regulation.toml`). Exit status 0 when every command is the
% recorded one bit for bit and every step is healthy, 1 otherwise (Octave prints a spurious
% message at exit on some builds: the status is what counts).
%
%   cd matlab && octave --no-gui --no-window-system replay_regulation.m [fixture.csv]
args = argv();
if numel(args) >= 1
  fixture = args{1};
else
  fixture = fullfile('..', 'flight-image', 'fixtures', 'paper_regulation_head.csv');
end

fid = fopen(fixture, 'r');
if fid < 0
  fprintf(2, '%s: cannot open\n', fixture);
  exit(2);
end
header = strsplit(strtrim(fgetl(fid)), ',');
fclose(fid);
data = dlmread(fixture, ',', 1, 0);
col = @(prefix) find(strncmp(header, prefix, numel(prefix)));
qc = col('q_'); qdc = col('qd_'); uc = col('u_');
% 'q_' also matches no 'qd_' column ('qd_' does not start with 'q_'): 20 each.
if numel(qc) ~= 20 || numel(qdc) ~= 20 || numel(uc) ~= 20
  fprintf(2, '%s: expected 20 q_, qd_ and u_ columns\n', fixture);
  exit(2);
end

h = sms20_mex('init');
sms20_mex('start', h, [data(1, qc), data(1, qdc)]');
worst = 0; bad = 0;
for k = 1:rows(data)
  x = [data(k, qc), data(k, qdc)]';
  [u, health] = sms20_mex('step', h, data(k, 1), x);
  if health.error ~= 0 || health.mode ~= 0
    fprintf(2, 'step %d: error %d, mode %d\n', k, health.error, health.mode);
    bad = bad + 1;
  end
  recorded = data(k, uc)';
  if ~isequal(u, recorded)
    bad = bad + 1;
    worst = max(worst, max(abs(u - recorded)) / max(abs(recorded)));
  end
end
sms20_mex('close', h);

% Errors name the field and value.
try
  sms20_mex('init', struct('r', -ones(20, 1)));
  fprintf(2, 'a negative R was accepted\n'); bad = bad + 1;
catch err
  if ~strcmp(err.identifier, 'sms20:config') || isempty(strfind(err.message, 'r[0] = -1'))
    fprintf(2, 'unexpected error for a negative R: %s (%s)\n', err.message, err.identifier); bad = bad + 1;
  end
end

printf('Octave MEX: %d steps of the paper''s regulation, %d commands differ from the Rust run (largest relative difference %.3e)\n', rows(data), bad, worst);
exit(bad > 0);
