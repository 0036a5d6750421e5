import re, sys
bad = good = 0
pat = re.compile(r'^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z INFO (start|worker=(\d+) line=\d+ ([a-z])+ end)$')
for line in sys.stdin.buffer.read().decode(errors='replace').split('\n')[:-1]:
    m = pat.match(line)
    if m and (m.group(1) == 'start' or (len(set(line.split(' ')[4])) == 1 and chr(97 + int(m.group(2))) == line.split(' ')[4][0])): good += 1
    else: bad += 1
print(f"good={good} bad={bad}")
